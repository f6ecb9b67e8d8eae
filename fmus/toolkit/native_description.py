"""The model descriptions of the native FMUs, FMI 2.0 and 3.0, from one variable list.

One writer for both versions and both interfaces: the variables (dicts of name,
type, causality, variability, description, unit, start, in value-reference order)
and, for a model with continuous states, which variable is the derivative of which.
The ModelStructure and the LogCategories come from :mod:`fmus.toolkit.model_structure`, the
one writer the pythonfmu FMUs use too (an output variable may declare its
``dependencies``, see there).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol
from xml.etree import ElementTree

from .model_structure import LOG_CATEGORIES, structure, write_log_categories, write_model_structure
from .units import add_units, unit_definitions


class NativeFmu(Protocol):
    """What the writer needs of an FMU (fmus.toolkit.native_build.NativeFmu)."""

    model_identifier: str
    description: str
    default_experiment: dict
    derivatives: dict[str, str]

    def sources_for(self, fmi_version: str) -> tuple[Path, ...]: ...

__all__ = ["AUTHOR", "LOG_CATEGORIES", "TIME_NAME", "build_description", "model_description", "structure"]

AUTHOR = "tora-cosim"
GENERATION_TOOL = "tora-cosim fmus/toolkit/native_build.py"
#: FMI 3.0 wants one independent variable; its value reference follows the model's
#: (fmus/toolkit/native/fmi3_functions.c answers it with the current time).
TIME_NAME = "time"
_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _start_text(variable: dict) -> str:
    start, kind = variable["start"], variable.get("type", "Real")
    if kind == "Boolean":
        return "true" if start else "false"
    if kind == "Integer":
        return str(int(start))
    return repr(float(start))


def _header(fmu: NativeFmu, version: str, token: str) -> ElementTree.Element:
    attributes = {"fmiVersion": version, "modelName": fmu.model_identifier}
    attributes["guid" if version == "2.0" else "instantiationToken"] = token
    attributes.update(description=fmu.description, author=AUTHOR, generationTool=GENERATION_TOOL,
                      variableNamingConvention="structured")
    return ElementTree.Element("fmiModelDescription", attributes)


def _interfaces(root: ElementTree.Element, fmu: NativeFmu, version: str) -> None:
    if version == "2.0":
        common = dict(modelIdentifier=fmu.model_identifier, needsExecutionTool="false",
                      canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
                      canGetAndSetFMUstate="true", canSerializeFMUstate="true", providesDirectionalDerivative="false")
        interfaces = []
        if fmu.derivatives:
            interfaces.append(ElementTree.SubElement(root, "ModelExchange", completedIntegratorStepNotNeeded="true",
                                                     **common))
        interfaces.append(ElementTree.SubElement(
            root, "CoSimulation", canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
            canRunAsynchronuously="false", **common))
        for element in interfaces:
            sources = ElementTree.SubElement(element, "SourceFiles")
            for path in fmu.sources_for(version):
                if path.suffix == ".c":
                    ElementTree.SubElement(sources, "File", name=path.name)
        return
    common = dict(modelIdentifier=fmu.model_identifier, canGetAndSetFMUState="true", canSerializeFMUState="true",
                  providesDirectionalDerivatives="false", providesAdjointDerivatives="false")
    if fmu.derivatives:
        ElementTree.SubElement(root, "ModelExchange", needsCompletedIntegratorStep="false", **common)
    ElementTree.SubElement(root, "CoSimulation", canHandleVariableCommunicationStepSize="true",
                           hasEventMode="false", providesIntermediateUpdate="false",
                           canReturnEarlyAfterIntermediateUpdate="false", **common)


def _common_tail(root: ElementTree.Element, fmu: NativeFmu) -> None:
    write_log_categories(root)
    ElementTree.SubElement(root, "DefaultExperiment", {k: repr(v) for k, v in fmu.default_experiment.items()})


def _fmi2_variables(root: ElementTree.Element, variables: list[dict], derivatives: dict[str, str]) -> None:
    index = {v["name"]: i + 1 for i, v in enumerate(variables)}
    element = ElementTree.SubElement(root, "ModelVariables")
    for reference, v in enumerate(variables):
        attributes = dict(name=v["name"], valueReference=str(reference), description=v["description"],
                          causality=v["causality"])
        if v["variability"] is not None:
            attributes["variability"] = v["variability"]
        scalar = ElementTree.SubElement(element, "ScalarVariable", attributes)
        typed = {} if v["start"] is None else {"start": _start_text(v)}
        if v["name"] in derivatives:
            typed["derivative"] = str(index[derivatives[v["name"]]])
        ElementTree.SubElement(scalar, v.get("type", "Real"), typed)


def _fmi3_variables(root: ElementTree.Element, variables: list[dict], derivatives: dict[str, str]) -> None:
    element = ElementTree.SubElement(root, "ModelVariables")
    ElementTree.SubElement(element, "Float64", name=TIME_NAME, valueReference=str(len(variables)),
                           causality="independent", variability="continuous",
                           description="Simulation time [s]", unit="s")
    reference = {v["name"]: i for i, v in enumerate(variables)}
    for i, v in enumerate(variables):
        attributes = dict(name=v["name"], valueReference=str(i), description=v["description"],
                          causality=v["causality"])
        if v["variability"] is not None:
            attributes["variability"] = v["variability"]
        if v["start"] is not None:
            attributes["start"] = _start_text(v)
        if v.get("unit") and v.get("type", "Real") == "Real":
            attributes["unit"] = v["unit"]
        if v["name"] in derivatives:
            attributes["derivative"] = str(reference[derivatives[v["name"]]])
        ElementTree.SubElement(element, _FMI3_TYPES[v.get("type", "Real")], attributes)


def model_description(variables: list[dict], token: str, fmu: NativeFmu, version: str = "2.0") -> bytes:
    """modelDescription.xml of a native FMU for FMI ``version`` ("2.0" or "3.0"):
    co-simulation, and Model Exchange too where the FMU declares derivatives."""
    root = _header(fmu, version, token)
    _interfaces(root, fmu, version)
    if version == "3.0":
        units = {v["unit"] for v in variables if v.get("unit") and v.get("type", "Real") == "Real"} | {"s"}
        root.append(unit_definitions(units))
    _common_tail(root, fmu)
    (_fmi2_variables if version == "2.0" else _fmi3_variables)(root, variables, fmu.derivatives)
    declared = getattr(fmu, "dependencies", None) or {}
    structured = [{**v, "dependencies": list(declared[v["name"]]),
                   "dependenciesKind": ["dependent"] * len(declared[v["name"]])} if v["name"] in declared else v
                  for v in variables]
    write_model_structure(root, structured, fmu.derivatives, version)
    ElementTree.indent(root, space="  ")
    xml = ('<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n")
    if version == "2.0":
        return add_units(xml.encode("utf-8"), {v["name"]: v.get("unit", "") for v in variables})
    return xml.encode("utf-8")


def build_description(fmu: NativeFmu, version: str) -> bytes:
    """sources/buildDescription.xml (FMI 3.0 section 2.5): the C files, the include
    folder, libm; the instantiation token comes with the sources (model_guid.h)."""
    root = ElementTree.Element("fmiBuildDescription", fmiVersion=version)
    configuration = ElementTree.SubElement(root, "BuildConfiguration", modelIdentifier=fmu.model_identifier)
    files = ElementTree.SubElement(configuration, "SourceFileSet", language="C99")
    for path in fmu.sources_for(version):
        if path.suffix == ".c":
            ElementTree.SubElement(files, "SourceFile", name=path.name)
    ElementTree.SubElement(files, "IncludeDirectory", name=".")
    ElementTree.SubElement(configuration, "Library", name="m")
    ElementTree.indent(root, space="  ")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="unicode") +
            "\n").encode("utf-8")
