"""SSP 1.0 system files: write one from FMUs and connections, read one for the master.

Written with the literal ``ssd:``/``ssc:``/``ssv:`` prefixes that third-party SSP
readers (libcosim, Ecos) insist on, the FMUs under ``resources/``, and the
communication step both as libcosim's ``osp:FixedStepAlgorithm`` annotation and
for our own master.  Read with fmpy's SSD reader (which validates against the SSP
schema) plus the few things it leaves out.

Named parameter sets.  SSP 1.0 has no optional, named parameter set: a component's
ssd:ParameterBindings all apply.  Masters differ (docs/other-tools.md):

* ours applies the bindings marked ``<domain>.parameter-set`` only when asked
  by name (``--parameter-set``), all others always;
* Ecos applies exactly one set, the one named in ``init(parameter_set=...)``, and
  none without a name;
* libcosim (libcosimc, libcosimpy) applies each component's *first* ParameterSet and
  offers no choice.

So each named set is written self-contained (the component's start values, then
the set's own values), and ``SystemSpec.default_parameter_set`` says which one goes
first on every component, for the masters that cannot choose.
"""

from __future__ import annotations

import math
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence
from xml.dom import minidom
from xml.etree import ElementTree as ET

from .archives import MAX_FMU_BYTES, check_member_name, extract_checked, read_member
from .literals import parse_real
from .master import Connection, MasterError
from .tempfolders import make_temp_folder

__all__ = [
    "ComponentSpec",
    "LoadedSystem",
    "BoundValue",
    "SspError",
    "SystemSpec",
    "load_ssp",
    "write_ssp",
]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
#: The annotation type written on a named parameter set (SystemSpec.parameter_set_annotation);
#: a reader takes any annotation type that ends in PARAMETER_SET_SUFFIX as that mark, so
#: that an application may write its own (reverse-domain) name.
PARAMETER_SET_ANNOTATION = "org.orchestrator.parameter-set"
PARAMETER_SET_SUFFIX = ".parameter-set"


class SspError(MasterError):
    """An SSP file that cannot be read as a system; the message names the file."""


class BoundValue(str):
    """A parameter value as an SSP binds it: its text, and ``ssp_type``, the ssv
    element it came in (Real, Integer, Boolean, String, Enumeration), which must fit
    the variable it is applied to (see :func:`orchestrator.fmu_slave.parse_value`)."""

    ssp_type: str

    def __new__(cls, text: str, ssp_type: str) -> "BoundValue":
        value = super().__new__(cls, text)
        value.ssp_type = ssp_type
        return value

    def __reduce__(self):  # pickled to sweep workers as its text and type
        return BoundValue, (str(self), self.ssp_type)


@dataclass
class ComponentSpec:
    """One FMU instance of a system: its name, FMU file and start values."""

    name: str
    fmu: Path
    start_values: dict[str, object] = field(default_factory=dict)
    connectors: list[tuple[str, str, str]] = field(default_factory=list)  # (name, kind, type)


@dataclass
class SystemSpec:
    """A system as the master runs it: components in stepping order and connections."""

    name: str
    components: list[ComponentSpec]
    connections: list[Connection]
    step_size: float | None = None
    start_time: float = 0.0
    stop_time: float | None = None
    parameter_sets: dict[str, dict[str, dict[str, object]]] = field(default_factory=dict)
    #: The named set written first on every component, so that readers that apply one
    #: set per component without being asked (libcosim) apply it; None: the plain start
    #: values come first.  Our own master ignores the order.
    default_parameter_set: str | None = None
    #: Written as the SSD's generationTool, and as the annotation type on named sets.
    generation_tool: str = "orchestrator"
    parameter_set_annotation: str = PARAMETER_SET_ANNOTATION

    def component(self, name: str) -> ComponentSpec:
        for component in self.components:
            if component.name == name:
                return component
        raise MasterError(f"there is no instance {name!r} in system {self.name!r}")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _typed_value(parent: ET.Element, prefix: str, value: object) -> None:
    bound = getattr(value, "ssp_type", None)
    if bound is not None:  # read from an SSP: written back as it came
        ET.SubElement(parent, _q(prefix, bound), value=str(value))
    elif isinstance(value, bool):
        ET.SubElement(parent, _q(prefix, "Boolean"), value="true" if value else "false")
    elif isinstance(value, int):
        ET.SubElement(parent, _q(prefix, "Integer"), value=str(value))
    else:
        ET.SubElement(parent, _q(prefix, "Real"), value=repr(float(value)))


def write_ssp(path: Path, system: SystemSpec) -> Path:
    """Write ``system`` as an .ssp archive with its FMUs under resources/.

    ``parameter_sets`` become named, inline ssv:ParameterSets on their components,
    marked by an annotation so that only masters asked for them apply them.  Each
    holds the component's start values too (a master that applies one set gets
    everything), and ``default_parameter_set`` is the first binding of every
    component, else the plain start values are (see the module docstring).
    """
    default = system.default_parameter_set
    if default is not None and default not in system.parameter_sets:
        known = ", ".join(sorted(system.parameter_sets)) or "none"
        raise SspError(f"default parameter set {default!r} is not one of the system's parameter sets ({known})")
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=system.name)
    if not system.parameter_set_annotation.endswith(PARAMETER_SET_SUFFIX):
        raise SspError(f"parameter set annotation {system.parameter_set_annotation!r} does not end in"
                       f" {PARAMETER_SET_SUFFIX!r}: readers would apply its sets always")
    root.set("generationTool", system.generation_tool)
    xml_system = ET.SubElement(root, _q("ssd", "System"), name=system.name)
    elements = ET.SubElement(xml_system, _q("ssd", "Elements"))
    sources = {}
    for component in system.components:
        source = f"resources/{Path(component.fmu).name}"
        sources[source] = Path(component.fmu)
        xml_component = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            name=component.name,
            type="application/x-fmu-sharedlibrary",
            source=source,
        )
        if component.connectors:
            connectors = ET.SubElement(xml_component, _q("ssd", "Connectors"))
            for name, kind, kind_type in component.connectors:
                connector = ET.SubElement(connectors, _q("ssd", "Connector"), name=name, kind=kind)
                ET.SubElement(connector, _q("ssc", kind_type))
        bindings = _component_bindings(component, system.parameter_sets, default)
        if bindings:
            xml_bindings = ET.SubElement(xml_component, _q("ssd", "ParameterBindings"))
            for set_name, values in bindings:
                _write_binding(xml_bindings, set_name, values, system.parameter_set_annotation)
    connections = ET.SubElement(xml_system, _q("ssd", "Connections")) if system.connections else None
    for c in system.connections:
        ET.SubElement(
            connections,
            _q("ssd", "Connection"),
            startElement=c.source_instance,
            startConnector=c.source_variable,
            endElement=c.target_instance,
            endConnector=c.target_variable,
        )
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(system.start_time))
    if system.stop_time is not None:
        experiment.set("stopTime", repr(system.stop_time))
    if system.step_size is not None:
        annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
        annotation = ET.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
        algorithm = ET.SubElement(annotation, _q("osp", "Algorithm"))
        ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(system.step_size))
    text = minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(indent="  ", encoding="UTF-8")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".part")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("SystemStructure.ssd", text)
            for source, fmu in sources.items():
                archive.write(fmu, source, compress_type=zipfile.ZIP_STORED)  # FMUs are zips already
        partial.replace(path)
    except BaseException:  # an interrupted write leaves no part file
        partial.unlink(missing_ok=True)
        raise
    return path


def _component_bindings(
    component: ComponentSpec, parameter_sets: dict[str, dict[str, dict[str, object]]], default: str | None
) -> list[tuple[str | None, dict[str, object]]]:
    """(set name or None for the start values, values) in the order they are written."""
    start = dict(component.start_values)
    named = {name: {**start, **values.get(component.name, {})} for name, values in parameter_sets.items()}
    if not any(named.values()):
        return [(None, start)] if start else []
    plain = [(None, start)] if start else []
    if default is not None:
        rest = [(name, values) for name, values in named.items() if name != default and values]
        return [(default, named[default])] + plain + rest
    # Written even when empty: a reader that applies the first set must not pick a named one.
    return [(None, start)] + [(name, values) for name, values in named.items() if values]


def _write_binding(parent: ET.Element, set_name: str | None, values: dict[str, object], annotation: str) -> None:
    binding = ET.SubElement(parent, _q("ssd", "ParameterBinding"))
    holder = ET.SubElement(binding, _q("ssd", "ParameterValues"))
    parameter_set = ET.SubElement(holder, _q("ssv", "ParameterSet"), version="1.0", name=set_name or "defaults")
    parameters = ET.SubElement(parameter_set, _q("ssv", "Parameters"))
    for name, value in values.items():
        parameter = ET.SubElement(parameters, _q("ssv", "Parameter"), name=name)
        _typed_value(parameter, "ssv", value)
    if set_name is not None:
        annotations = ET.SubElement(binding, _q("ssd", "Annotations"))
        ET.SubElement(annotations, _q("ssc", "Annotation"), type=annotation)


@dataclass
class LoadedSystem:
    """A system read from an .ssp, with the folder its FMUs were extracted to."""

    spec: SystemSpec
    folder: Path

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> "LoadedSystem":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def load_ssp(path: Path) -> LoadedSystem:
    """Read an .ssp: components (in file order), connections, start values, step size."""
    path = Path(path)
    if not path.exists():
        raise SspError(f"{path}: no such file")
    if not zipfile.is_zipfile(path):
        raise SspError(f"{path}: not an SSP (not a zip archive)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "SystemStructure.ssd" not in names:
                raise SspError(f"{path}: not an SSP (no SystemStructure.ssd)")
            ssd_text = read_member(archive, "SystemStructure.ssd", path)
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, ValueError, NotImplementedError) as error:
        raise SspError(f"{path}: not an SSP ({error})") from None
    _validate_ssd(path)
    root = ET.fromstring(ssd_text)
    xml_system = root.find("ssd:System", NS)
    folder = make_temp_folder("orchestrator-ssp-")
    try:
        with zipfile.ZipFile(path) as archive:
            components, parameter_sets = [], {}
            for element in xml_system.findall("ssd:Elements/*", NS):
                name = element.get("name")
                if element.tag != _q("ssd", "Component"):
                    raise SspError(f"{path}: element {name!r}: nested systems and signal dictionaries are not supported")
                source = element.get("source", "")
                check_member_name(source, path, f"component {name!r}: source")
                if source not in names:
                    raise SspError(f"{path}: component {name!r} refers to {source!r}, which is not in the archive")
                extract_checked(path, folder, [source], MAX_FMU_BYTES)
                start_values, named = _bindings(element, archive, path)
                for set_name, values in named.items():
                    parameter_sets.setdefault(set_name, {})[name] = values
                connectors = [
                    (c.get("name"), c.get("kind"), "") for c in element.findall("ssd:Connectors/ssd:Connector", NS)
                ]
                components.append(ComponentSpec(name, folder / source, start_values, connectors))
        connections = []
        for c in xml_system.findall("ssd:Connections/ssd:Connection", NS):
            if c.get("startElement") is None or c.get("endElement") is None:
                raise SspError(
                    f"{path}: connection {c.get('startConnector')} -> {c.get('endConnector')}: connections to the"
                    " system's own connectors are not supported"
                )
            connections.append(
                Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            )
        step_size, start_time, stop_time = _experiment(root, path)
        name = xml_system.get("name") or root.get("name") or path.stem
        spec = SystemSpec(name, components, connections, step_size, start_time, stop_time, parameter_sets)
        return LoadedSystem(spec, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _validate_ssd(path: Path) -> None:
    """fmpy's SSD reader checks the file against the SSP 1.0 schemas."""
    from fmpy.ssp.ssd import read_ssd

    try:
        read_ssd(str(path))
    except Exception as error:
        lines = [line.strip() for line in str(error).strip().splitlines() if line.strip()]
        detail = lines[1] if len(lines) > 1 else (lines[0] if lines else type(error).__name__)
        raise SspError(f"{path}: invalid SystemStructure.ssd ({detail})") from None


def _bindings(element: ET.Element, archive: zipfile.ZipFile, path: Path):
    """(start values always applied, named parameter sets applied on request)."""
    always: dict[str, object] = {}
    named: dict[str, dict[str, object]] = {}
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = binding.get("prefix", "")
        on_request = any(
            a.get("type", "").endswith(PARAMETER_SET_SUFFIX) for a in binding.findall("ssd:Annotations/ssc:Annotation", NS)
        )
        sets = binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
        source = binding.get("source")
        if source is not None:
            check_member_name(source, path, f"parameter binding of {element.get('name')!r}: source")
            try:
                sets.append(ET.fromstring(read_member(archive, source, path)))
            except KeyError:
                raise SspError(f"{path}: parameter binding of {element.get('name')!r} refers to missing {source!r}") from None
        for parameter_set in sets:
            values = {}
            for parameter in parameter_set.findall("ssv:Parameters/ssv:Parameter", NS):
                name = parameter.get("name")
                if prefix and name.startswith(prefix):
                    name = name[len(prefix):]
                typed = next(iter(parameter), None)
                if typed is not None:
                    values[name] = BoundValue(typed.get("value", ""), typed.tag.rpartition("}")[2])
            if on_request:
                named.setdefault(parameter_set.get("name", "unnamed"), {}).update(values)
            else:
                always.update(values)
    return always, named


def _experiment(root: ET.Element, path: Path) -> tuple[float | None, float, float | None]:
    """Step size (osp:FixedStepAlgorithm), start and stop time of ssd:DefaultExperiment;
    a value that is not a finite number, or a step that is not positive, is refused."""
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is None:
        return None, 0.0, None

    def number(element, attribute):
        text = element.get(attribute) if element is not None else None
        if text is None:
            return None
        try:
            value = parse_real(text, f"{path}: {attribute}")
        except MasterError:
            value = math.nan
        if not math.isfinite(value):
            raise SspError(f"{path}: {attribute}={text!r} is not a finite number")
        return value

    start = number(experiment, "startTime")
    stop = number(experiment, "stopTime")
    algorithm = experiment.find(".//osp:FixedStepAlgorithm", NS)
    step = number(algorithm, "baseStepSize")
    if step is not None and step <= 0.0:
        raise SspError(f"{path}: baseStepSize={algorithm.get('baseStepSize')!r} must be a positive number of seconds")
    return step, start if start is not None else 0.0, stop


def fmu_connectors(fmu_variables: Iterable, connected_inputs: Sequence[str]) -> list[tuple[str, str, str]]:
    """SSD connectors for a component: its connected inputs and all its outputs.

    Unconnected inputs are left out: fmpy's simulate_ssp requires every declared
    input connector to have a connection.
    """
    connectors = []
    for variable in fmu_variables:
        if variable.causality == "output" or (variable.causality == "input" and variable.name in connected_inputs):
            connectors.append((variable.name, variable.causality, _SSC_TYPES.get(variable.type, variable.type)))
    return connectors


#: SSP 1.0 connector types of FMI 3.0 variable types (FMI 2.0's names are SSP's own).
_SSC_TYPES = {"Float64": "Real", "Float32": "Real", "Int32": "Integer", "Int16": "Integer", "Int8": "Integer",
              "UInt16": "Integer", "UInt8": "Integer"}
