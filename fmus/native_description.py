"""The model descriptions of the native FMUs, FMI 2.0 and 3.0, from one variable list.

One writer for both versions and both interfaces: the variables (dicts of name,
type, causality, variability, description, unit, start, in value-reference order)
and, for a model with continuous states, which variable is the derivative of which.
The ModelStructure rule is written once (:func:`structure`): every output is an
Output; the state derivatives are Derivatives (ContinuousStateDerivative in 3.0); the
InitialUnknowns are the outputs, the derivatives and the calculated parameters whose
``initial`` is not "exact" (here all of them: none has a start).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol
from xml.etree import ElementTree

from .units import add_units, unit_definitions


class NativeFmu(Protocol):
    """What the writer needs of an FMU (fmus.native_build.NativeFmu)."""

    model_identifier: str
    description: str
    default_experiment: dict
    derivatives: dict[str, str]

    def sources_for(self, fmi_version: str) -> tuple[Path, ...]: ...

__all__ = ["AUTHOR", "LOG_CATEGORIES", "TIME_NAME", "build_description", "model_description", "structure"]

AUTHOR = "tora-cosim"
GENERATION_TOOL = "tora-cosim fmus/native_build.py"
#: The log categories of the native FMUs (those of pythonfmu's ToraPlant.fmu, in its
#: order); fmus/native/instance.c accepts exactly these names.
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}
#: FMI 3.0 wants one independent variable; its value reference follows the model's
#: (fmus/native/fmi3_functions.c answers it with the current time).
TIME_NAME = "time"
_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def structure(variables: list[dict], derivatives: dict[str, str]) -> dict[str, list[int]]:
    """Positions (0-based, value-reference order) of the Outputs, the Derivatives and
    the InitialUnknowns (FMI 2.0 section 2.2.8, FMI 3.0 section 2.4.8)."""
    outputs = [i for i, v in enumerate(variables) if v["causality"] == "output"]
    derived = [i for i, v in enumerate(variables) if v["name"] in derivatives]
    calculated = [i for i, v in enumerate(variables) if v["causality"] == "calculatedParameter"]
    return {"outputs": outputs, "derivatives": derived, "initial": sorted(set(outputs + derived + calculated))}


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
    categories = ElementTree.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ElementTree.SubElement(categories, "Category", name=name, description=text)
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


def _structure(root: ElementTree.Element, variables: list[dict], derivatives: dict[str, str], version: str,
               dependencies: dict[str, tuple[str, ...]] | None = None) -> None:
    """``dependencies`` (output -> inputs): a direct feedthrough FMU's outputs name
    what they depend on (dependenciesKind "dependent"); without, 'depends on all'."""
    positions = structure(variables, derivatives)
    dependencies = dependencies or {}
    position = {v["name"]: i for i, v in enumerate(variables)}
    element = ElementTree.SubElement(root, "ModelStructure")

    def declared(i: int, offset: int) -> dict[str, str]:
        inputs = dependencies.get(variables[i]["name"])
        if inputs is None:
            return {}
        return {"dependencies": " ".join(str(position[name] + offset) for name in inputs),
                "dependenciesKind": " ".join("dependent" for _ in inputs)}

    if version == "2.0":
        for tag, key in (("Outputs", "outputs"), ("Derivatives", "derivatives"), ("InitialUnknowns", "initial")):
            if positions[key]:
                parent = ElementTree.SubElement(element, tag)
                for i in positions[key]:
                    ElementTree.SubElement(parent, "Unknown", index=str(i + 1),
                                           **(declared(i, 1) if tag == "Outputs" else {}))
        return
    for tag, key in (("Output", "outputs"), ("ContinuousStateDerivative", "derivatives"),
                     ("InitialUnknown", "initial")):
        for i in positions[key]:
            ElementTree.SubElement(element, tag, valueReference=str(i), **(declared(i, 0) if tag == "Output" else {}))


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
    _structure(root, variables, fmu.derivatives, version, getattr(fmu, "dependencies", None))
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
