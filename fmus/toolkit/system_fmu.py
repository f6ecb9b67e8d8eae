"""Build a system of co-simulation FMUs as one FMU: fmpy's container FMU.

The FMU (e.g. ``ToraClosedLoop.fmu``: ToraPlant.fmu and SsgfptController.fmu) holds
the system's FMUs under ``resources/<Model>/`` and fmpy's prebuilt container library (written in Rust,
``fmpy/container_fmu/binaries/``) as its binary.  The container reads
``resources/container.json``: the components, the connections, and for each of its
own variables the component variable it stands for.  It steps every component over
its fixed step, then moves the outputs along the connections (Jacobi: the plant
gets the torque of the previous cycle), so the system's Jacobi parameter set
(for the TORA loop ``controller.response_delay = 1``) becomes the container's start values.

Everything comes from the system (:class:`orchestrator.ssp.SystemSpec`) and the
components' model descriptions: the container's outputs are every output of every
component, its parameters every parameter and calculated parameter, named
``<instance>.<variable>`` with the component's type, variability, start value,
range, unit and description.  Its step is the system's.

The container FMU carries fmpy's container library for every platform that fmpy
ships one for *and* every nested FMU has a binary for: Linux x86-64 always, Windows
x86-64 when the nested FMUs are the native ones built with the Windows cross compiler.
macOS is left out (no nested FMU has a macOS binary: a macOS user compiles them from
their sources/), aarch64 Linux too (fmpy ships no aarch64 Linux container library).

Differences from fmpy's own ``fmpy.container_fmu.cli.create_container_fmu``: that
one copies every container library whether the nested FMUs can run there or not, zips the archive
into the folder it is zipping (a stray ``Container.zip`` inside every FMU), and
would ship the connection types its writer gets wrong (:func:`map_fmi2_type_names`).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

__all__ = ["CONTAINER_IDENTIFIER", "ContainerDefectChanged", "SystemFmuRecipe", "build_system_fmu",
           "map_fmi2_type_names"]

#: The container library's name inside fmpy and inside the FMU.
CONTAINER_IDENTIFIER = "container_fmu"
CONTAINER_LIBRARY = Path("x86_64-linux") / f"{CONTAINER_IDENTIFIER}.so"
#: The container libraries fmpy ships: FMI 3.0 platform tuple -> (FMI 2.0 folder, suffix).
CONTAINER_PLATFORMS = {"x86_64-linux": ("linux64", ".so"), "x86_64-windows": ("win64", ".dll"),
                       "x86_64-darwin": ("darwin64", ".dylib"), "aarch64-darwin": ("aarch64-darwin", ".dylib")}
NESTED_LEFT_OUT = "extra/"
#: FMI 2 type names -> the type names of container.json (FMI 3 names).
FMI3_TYPE_OF = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: The variable types the container library accepts, as its deserializer lists them.
LIBRARY_TYPE_LIST = b"Float32Float64UInt8Int16UInt16Int32UInt32Int64UInt64BooleanStringBinaryClock"


@dataclass(frozen=True)
class SystemFmuRecipe:
    """What a system FMU's folder holds: its README.md and reference sets.  What it is
    made of is the system it is built from (an orchestrator.ssp.SystemSpec of the same
    name), which its application writes."""

    model_name: str
    folder: Path


class ContainerDefectChanged(RuntimeError):
    """fmpy's container writer or library no longer behaves as the workaround assumes."""


def map_fmi2_type_names(config_path: Path, library: Path) -> None:
    """Rewrite the FMI 2 type names fmpy's configuration writer leaves in container.json.

    Upstream defect (fmpy 0.3.32, ``fmpy/container_fmu/__init__.py``,
    ``write_configuration``): it maps ``Real``/``Integer`` to ``Float64``/``Int32``
    for the container's variables but copies each connection's ``variableType``
    verbatim from the FMI 2 model description, so a connection of two FMI 2 FMUs
    says ``"Real"``.  The container library (``fmpy/container_fmu/binaries/``, its
    ``VariableType`` enum) knows only the FMI 3 names and fails to instantiate:
    "unknown variant `Real`, expected one of `Float32`, `Float64`, ...".

    Fails loudly when the premise no longer holds: the written file has no FMI 2
    name left (the writer was fixed; this function can go) or the library no longer
    lists the FMI 3 names (a changed schema; the mapping would be wrong).
    """
    if LIBRARY_TYPE_LIST not in Path(library).read_bytes():
        raise ContainerDefectChanged(
            f"{library}: the container library no longer lists the type names {LIBRARY_TYPE_LIST.decode()!r}; "
            "check fmus/toolkit/system_fmu.py:map_fmi2_type_names against this fmpy release"
        )
    data = json.loads(Path(config_path).read_text(encoding="utf-8"))
    entries = [*data["variables"], *data["connections"]]
    fmi2_names = [entry["variableType"] for entry in entries if entry["variableType"] in ("Real", "Integer")]
    if not fmi2_names:
        raise ContainerDefectChanged(
            f"{config_path}: fmpy's write_configuration wrote no FMI 2 type name: it was fixed upstream, "
            "remove fmus/toolkit/system_fmu.py:map_fmi2_type_names"
        )
    for entry in entries:
        entry["variableType"] = FMI3_TYPE_OF.get(entry["variableType"], entry["variableType"])
    Path(config_path).write_text(json.dumps(data, indent=4), encoding="utf-8")


def _container_library() -> Path:
    import fmpy.container_fmu

    return Path(fmpy.container_fmu.__file__).parent / "binaries" / CONTAINER_LIBRARY


def container_platforms(components, fmi_version: str) -> dict[str, Path]:
    """binaries/ folder of the container FMU -> fmpy's container library, for every
    platform that fmpy ships a library for and every component has a binary for."""
    chosen = {}
    for platform, (fmi2_folder, suffix) in CONTAINER_PLATFORMS.items():
        library = _container_library().parent.parent / platform / f"{CONTAINER_IDENTIFIER}{suffix}"
        if not library.exists():
            continue
        for component in components:
            nested = fmi2_folder if component.modelDescription.fmiVersion.startswith("2") else platform
            with zipfile.ZipFile(component.filename) as archive:
                if not any(name.startswith(f"binaries/{nested}/") for name in archive.namelist()):
                    break
        else:
            chosen[fmi2_folder if fmi_version == "2.0" else platform] = library
    return chosen


def _literal(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _container_variable(variable, name: str, start: object | None):
    """The container's copy of a component variable (fmpy's ModelVariable)."""
    from attrs import evolve

    # A component's Model Exchange form (the plant's derivative relations) is no part
    # of the co-simulation container.
    copied = evolve(variable, name=name, valueReference=None, derivative=None)
    if variable.causality in ("output", "calculatedParameter") and variable.initial == "calculated":
        # the default, left implicit: the FMI Library (libcosim) rejects an explicit
        # initial="calculated" on Integer and Boolean outputs as lacking a start value
        copied.initial = None
    if start is not None:
        copied.start = start
    return copied


def _start_of(variable, override: object) -> str:
    """A parameter set's value as a start literal of the variable's type (fmpy's model
    descriptions and container.json hold start values as text)."""
    text = _literal(override).strip()
    if variable.type == "Boolean":
        return "true" if text.lower() in ("true", "1") else "false"
    return text


def build_system_fmu(
    system,
    out_dir: Path,
    model_name: str,
    parameter_set: str | None = None,
    readme: Path | None = None,
    description: str = "",
    fmi_version: str = "2.0",
) -> Path:
    """Write ``<model_name>.fmu`` to out_dir from the system's FMUs and connections.

    ``parameter_set`` (a named set of the system, e.g. the Jacobi one) gives the
    container's start values; ``readme`` goes to ``documentation/README.md``.
    """
    from fmpy import read_model_description
    from fmpy.container_fmu import write_configuration
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import (
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        ModelVariable,
        Unknown,
        write_model_description,
    )

    if system.step_size is None:
        raise ValueError(f"system {system.name!r} has no step size: the container needs its fixed step")
    overrides: Mapping[str, Mapping[str, object]] = system.parameter_sets.get(parameter_set, {}) if parameter_set else {}
    if parameter_set and parameter_set not in system.parameter_sets:
        raise ValueError(f"system {system.name!r} has no parameter set {parameter_set!r}")
    library = _container_library()
    if not library.exists():
        raise FileNotFoundError(f"{library}: fmpy's container library is missing")

    components, described, units, variables, mappings = [], {}, {}, [], {}
    outputs = []
    for spec in system.components:
        md = read_model_description(spec.fmu, validate=False)
        component = Component(name=spec.name, filename=Path(spec.fmu), modelDescription=md)
        components.append(component)
        described[spec.name] = (component, {v.name: v for v in md.modelVariables})
        for unit in md.unitDefinitions:
            units.setdefault(unit.name, unit)
        for variable in md.modelVariables:
            if variable.causality not in ("parameter", "calculatedParameter", "output"):
                continue
            start = None
            values = {**spec.start_values, **overrides.get(spec.name, {})}
            if variable.causality == "parameter" and variable.name in values:
                start = _start_of(variable, values[variable.name])
            own = _container_variable(variable, f"{spec.name}.{variable.name}", start)
            variables.append(own)
            mappings[own] = [(component, variable)]
            if variable.causality == "output":
                outputs.append(own)

    connections = []
    for c in system.connections:
        source, source_variables = described[c.source_instance]
        target, target_variables = described[c.target_instance]
        connections.append(Connection(source, [source_variables[c.source_variable]],
                                      target, [target_variables[c.target_variable]]))

    token = str(uuid.uuid5(uuid.NAMESPACE_URL, "tora-cosim:" + ":".join(
        f"{component.name}={component.modelDescription.guid}" for component in components
    ) + f":{model_name}:{parameter_set}"))
    unknowns = [v for v in variables if v.causality == "output" or v.causality == "calculatedParameter"]
    description_text = description or f"{system.name} as one FMU (fmpy container, fixed step {system.step_size!r} s)"
    model_description = ModelDescription(
        fmiVersion=fmi_version,
        modelName=model_name,
        instantiationToken=token,
        description=description_text,
        generationTool="tora-cosim (fmpy container FMU)",
        coSimulation=CoSimulation(
            modelIdentifier=CONTAINER_IDENTIFIER,
            fixedInternalStepSize=system.step_size,
            canHandleVariableCommunicationStepSize=True,
        ),
        defaultExperiment=DefaultExperiment(
            startTime=system.start_time, stopTime=system.stop_time, stepSize=system.step_size
        ),
        unitDefinitions=list(units.values()),
        modelVariables=variables,
    )
    model_description.outputs = [Unknown(variable=v) for v in outputs]
    model_description.initialUnknowns = [Unknown(variable=v) for v in unknowns]
    # The library reads value reference 0 as its time and i as container.json's
    # variables[i - 1] (in the order of the mappings).  FMI 2 needs no time variable,
    # and the FMI Library (libcosim) refuses one without a start value, so there is none;
    # FMI 3 wants its independent variable.
    for reference, variable in enumerate(variables, start=1):
        variable.valueReference = reference
    if fmi_version != "2.0":
        time = ModelVariable(name="time", causality="independent", variability="continuous", type="Float64",
                             valueReference=0, description="Simulation time")
        model_description.modelVariables = [time, *variables]
    configuration = Configuration(
        parallelDoStep=False,  # pythonfmu FMUs share one interpreter
        modelDescription=model_description,
        components=components,
        connections=connections,
        variableMappings=mappings,
    )

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{model_name}.fmu"
    with tempfile.TemporaryDirectory(prefix="tora-container-") as tmp:
        stage = Path(tmp)
        (stage / "resources").mkdir()
        for component in components:
            with zipfile.ZipFile(component.filename) as nested:
                # A nested FMU's own reference sets are of no use inside the container.
                members = [name for name in nested.namelist() if not name.startswith(NESTED_LEFT_OUT)]
                nested.extractall(stage / "resources" / component.filename.stem, members)
        write_model_description(model_description, stage / "modelDescription.xml")
        write_configuration(configuration, stage / "resources" / "container.json")
        if fmi_version == "2.0":  # (FMI 3 components have the FMI 3 type names already)
            map_fmi2_type_names(stage / "resources" / "container.json", library)
        for folder, platform_library in container_platforms(components, fmi_version).items():
            binary = stage / "binaries" / folder / platform_library.name
            binary.parent.mkdir(parents=True)
            shutil.copyfile(platform_library, binary)
        if readme is not None and Path(readme).exists():
            (stage / "documentation").mkdir()
            shutil.copyfile(readme, stage / "documentation" / "README.md")
        partial = target.with_suffix(".fmu.part")
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED, compresslevel=6) as sink:
                for path in sorted(p for p in stage.rglob("*") if p.is_file()):
                    sink.write(path, path.relative_to(stage).as_posix())
            partial.replace(target)
        except BaseException:  # an interrupted build leaves no part file
            partial.unlink(missing_ok=True)
            raise
    return target
