"""The ModelStructure and the LogCategories of every FMU the project builds, written once.

Both builders use it: :mod:`fmus.toolkit.native_description` for the native FMUs (FMI 2.0 and
3.0) and :func:`fmus.toolkit.pythonfmu_compat.complete_model_structure` for the pythonfmu ones
(whose builder writes Outputs but never the InitialUnknowns FMI 2.0 requires).

The rule (FMI 2.0 section 2.2.8, FMI 3.0 section 2.4.8): every output is an Output;
the state derivatives are Derivatives (ContinuousStateDerivative in 3.0); the
InitialUnknowns are the outputs and the state derivatives whose ``initial`` is not
"exact", and the calculated parameters.  An output may declare what it depends on:
``dependencies``, the names of the inputs and states it depends on ([] for none), and
optionally ``dependenciesKind``, one kind per dependency; without them it depends on
all (the standard's default).
"""

from __future__ import annotations

from typing import Mapping, Sequence
from xml.etree import ElementTree

__all__ = ["DEPENDENCY_KINDS", "LOG_CATEGORIES", "StructureError", "structure", "write_log_categories",
           "write_model_structure"]

#: The log categories of every FMU of the project (pythonfmu's Fmi2Slave defaults, in
#: their order); fmus/toolkit/native/instance.c accepts exactly these names.
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}
#: The dependenciesKind values both standards allow on an output.
DEPENDENCY_KINDS = ("dependent", "constant", "fixed", "tunable", "discrete")


class StructureError(ValueError):
    """An output's declared dependencies name something it cannot depend on."""


def structure(variables: Sequence[Mapping], derivatives: Mapping[str, str]) -> dict[str, list[int]]:
    """Positions (0-based, in the order of ``variables``) of the Outputs, the
    Derivatives and the InitialUnknowns.  ``variables``: mappings with ``name``,
    ``causality`` and, if set, ``initial``; ``derivatives``: derivative -> state."""
    outputs = [i for i, v in enumerate(variables) if v["causality"] == "output"]
    derived = [i for i, v in enumerate(variables) if v["name"] in derivatives]
    initial = [i for i, v in enumerate(variables)
               if ((v["causality"] == "output" or v["name"] in derivatives) and v.get("initial") != "exact")
               or v["causality"] == "calculatedParameter"]
    return {"outputs": outputs, "derivatives": derived, "initial": initial}


def _dependency_attributes(variable: Mapping, variables: Sequence[Mapping], derivatives: Mapping[str, str],
                           references: Sequence[int]) -> dict[str, str]:
    """dependencies / dependenciesKind of an output that declares them (as indices in
    FMI 2.0, value references in 3.0: ``references``)."""
    names = variable.get("dependencies")
    if names is None:
        return {}
    position = {v["name"]: i for i, v in enumerate(variables)}
    states = set(derivatives.values())
    for name in names:
        if name not in position or (variables[position[name]]["causality"] != "input" and name not in states):
            raise StructureError(f"output {variable['name']!r} depends on {name!r}: not an input or a state")
    attributes = {"dependencies": " ".join(str(references[position[name]]) for name in names)}
    kinds = variable.get("dependenciesKind")
    if kinds is not None:
        if len(kinds) != len(names) or any(kind not in DEPENDENCY_KINDS for kind in kinds):
            raise StructureError(f"output {variable['name']!r}: dependenciesKind {list(kinds)} needs one of "
                                 f"{', '.join(DEPENDENCY_KINDS)} per dependency ({len(names)})")
        attributes["dependenciesKind"] = " ".join(kinds)
    return attributes


def write_model_structure(root: ElementTree.Element, variables: Sequence[Mapping], derivatives: Mapping[str, str],
                          version: str, value_references: Sequence[int] | None = None) -> ElementTree.Element:
    """Replace (or add, last) the ``ModelStructure`` of a model description's root for
    FMI ``version``; FMI 2.0 refers to a variable by its 1-based position, FMI 3.0 by
    its value reference (``value_references``, default the position)."""
    positions = structure(variables, derivatives)
    if version == "2.0":
        references = [i + 1 for i in range(len(variables))]
    else:
        references = list(value_references) if value_references is not None else list(range(len(variables)))
    for old in root.findall("ModelStructure"):
        root.remove(old)
    element = ElementTree.SubElement(root, "ModelStructure")
    attribute = "index" if version == "2.0" else "valueReference"
    tags = ((("Outputs", "outputs"), ("Derivatives", "derivatives"), ("InitialUnknowns", "initial")) if version == "2.0"
            else (("Output", "outputs"), ("ContinuousStateDerivative", "derivatives"), ("InitialUnknown", "initial")))
    for tag, key in tags:
        if version == "2.0" and positions[key]:
            parent = ElementTree.SubElement(element, tag)
            tag = "Unknown"
        elif version == "2.0":
            continue
        else:
            parent = element
        for i in positions[key]:
            attributes = {attribute: str(references[i])}
            if key == "outputs":
                attributes.update(_dependency_attributes(variables[i], variables, derivatives, references))
            ElementTree.SubElement(parent, tag, attributes)
    return element


#: What follows LogCategories in a model description, in the schemas' order (both versions).
_AFTER_LOG_CATEGORIES = ("DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")


def write_log_categories(root: ElementTree.Element) -> ElementTree.Element:
    """Put the project's ``LogCategories`` into a model description's root: in place of
    one it has, else before what the schema puts after it (else last)."""
    element = ElementTree.Element("LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ElementTree.SubElement(element, "Category", name=name, description=text)
    children = list(root)
    old = root.find("LogCategories")
    following = [i for i, child in enumerate(children) if child.tag in _AFTER_LOG_CATEGORIES]
    if old is not None:
        root.insert(children.index(old), element)
        root.remove(old)
    elif following:
        root.insert(following[0], element)
    else:
        root.append(element)
    return element
