"""FMI 2.0 units for a model description: ``UnitDefinitions`` and each Real's ``unit``.

The units come from the Python definitions that also define the variables (the
parameter dataclasses' ``unit`` metadata, the slaves' signal tables); pythonfmu
writes no unit attribute, so without this step tools show no units (the unit is
also in each description, which stays as it is).  :func:`add_units` takes any FMI
2.0 model description, so a generator other than pythonfmu's can use it too.
"""

from __future__ import annotations

import dataclasses
from types import ModuleType
from xml.dom import minidom
from xml.etree import ElementTree

__all__ = ["BASE_UNITS", "add_units", "pretty_xml", "unit_definitions", "units_of_slave_module"]

#: FMI unit name -> SI base-unit exponents (FMI 2.0 section 2.2.2, BaseUnit).
BASE_UNITS: dict[str, dict[str, int]] = {
    "rad": {"rad": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s2": {"m": 1, "s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "1/s": {"s": -1},
    "s2/rad": {"s": 2, "rad": -1},
    "s2/m": {"s": 2, "m": -1},
    "1/rad2": {"rad": -2},
    "1/m2": {"m": -2},
}


def pretty_xml(root: ElementTree.Element) -> bytes:
    """The document indented, without the blank lines minidom keeps from the original."""
    text = ElementTree.tostring(root, encoding="unicode")
    pretty = minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")
    return b"\n".join(line for line in pretty.splitlines() if line.strip()) + b"\n"


class UnitError(ValueError):
    """A unit with no BASE_UNITS entry, or a unit for a variable that does not exist."""


def unit_definitions(units: set[str] | list[str]) -> ElementTree.Element:
    """``<UnitDefinitions>`` with one ``<Unit>`` (and its ``<BaseUnit>``) per name, sorted."""
    element = ElementTree.Element("UnitDefinitions")
    for name in sorted(set(units)):
        if name not in BASE_UNITS:
            raise UnitError(f"unit {name!r} has no base-unit definition in fmus/toolkit/units.py")
        unit = ElementTree.SubElement(element, "Unit", name=name)
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return element


def add_units(xml: bytes, units_by_name: dict[str, str]) -> bytes:
    """The model description with ``unit`` on each named Real and the matching
    ``UnitDefinitions`` (placed where FMI 2.0's schema wants it, before TypeDefinitions).

    Empty units are skipped (dimensionless, or a unit that depends on the axis); a
    name that is not a Real variable of the description raises UnitError.
    """
    root = ElementTree.fromstring(xml)
    reals = {
        variable.get("name"): variable.find("Real")
        for variable in root.find("ModelVariables").findall("ScalarVariable")
        if variable.find("Real") is not None
    }
    used = {name: unit for name, unit in units_by_name.items() if unit}
    unknown = sorted(set(used) - set(reals))
    if unknown:
        raise UnitError(f"units given for {', '.join(unknown)}, which are not Real variables of the model")
    for name, unit in used.items():
        reals[name].set("unit", unit)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used:
        children = list(root)
        # Schema order: UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment, ...
        first = next(
            (i for i, child in enumerate(children) if child.tag not in ("ModelExchange", "CoSimulation")), len(children)
        )
        root.insert(first, unit_definitions(set(used.values())))
    return pretty_xml(root)


def units_of_slave_module(module: ModuleType) -> dict[str, str]:
    """Variable name -> unit from a slave module of ours: the fields of its parameter
    dataclasses (metadata ``unit``) and its ``INPUTS``/``OUTPUTS`` tables of
    (name, type, description, unit, start)."""
    units: dict[str, str] = {}
    for value in vars(module).values():
        if isinstance(value, type) and dataclasses.is_dataclass(value) and value.__name__.endswith("Parameters"):
            units.update({f.name: f.metadata.get("unit", "") for f in dataclasses.fields(value)})
    for table in ("INPUTS", "OUTPUTS"):
        units.update({row[0]: row[3] for row in getattr(module, table, ())})
    return units
