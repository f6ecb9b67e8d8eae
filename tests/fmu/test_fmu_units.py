"""FMI 2.0 units in the FMUs (pythonfmu and native): UnitDefinitions and each Real's
unit attribute, from the Python definitions, descriptions unchanged."""

from __future__ import annotations

import dataclasses
import zipfile
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description

from controller.parameters import ControllerParameters
from fmus.toolkit.units import UnitError, add_units, unit_definitions
from tests.plant import PlantParameters, physics

#: Units written out here from the Python tables (not through fmus/toolkit/units.py).
EXPECTED = {
    "ToraPlant": {
        **{f.name: f.metadata["unit"] for f in dataclasses.fields(PlantParameters)},
        **{name: unit for name, _, unit, _ in physics.INPUT_SIGNALS},
        **{name: unit for name, _, unit in physics.OUTPUT_SIGNALS},
    },
    "SsgfptController": {
        **{f.name: f.metadata["unit"] for f in dataclasses.fields(ControllerParameters)},
        "q1": "rad", "q2": "rad", "q3": "m", "dq1": "rad/s", "dq2": "rad/s", "dq3": "m/s",
        "ddq1": "rad/s2", "ddq2": "rad/s2", "ddq3": "m/s2",
        "Q1": "N.m", "qN1": "rad", "qN2": "rad", "qN3": "m",
    },
}
#: Each native FMU declares the units of its pythonfmu twin.
TWINS = {"ToraPlantNative": "ToraPlant", "SsgfptControllerNative": "SsgfptController"}


@pytest.mark.parametrize("fmu", [*EXPECTED, *TWINS])
def test_every_real_with_a_unit_in_the_python_definitions_carries_it(built, fmu):
    model = TWINS.get(fmu, fmu)
    description = read_model_description(str(built / f"{fmu}.fmu"))
    reals = {v.name: v for v in description.modelVariables if v.type == "Real"}
    expected = {name: unit for name, unit in EXPECTED[model].items() if unit and name in reals}
    assert {name: v.unit for name, v in reals.items() if v.unit} == expected
    assert {"rad", "m", "N.m"} <= set(expected.values())
    # The description keeps its unit, as before.
    assert all(reals[name].description.endswith(f"[{unit}]") for name, unit in expected.items())
    definitions = {unit.name: unit.baseUnit for unit in description.unitDefinitions}
    assert set(definitions) == set(expected.values())
    torque = definitions.get("N.m")
    assert torque is not None and (torque.kg, torque.m, torque.s, torque.rad) == (1, 2, -2, 0)


def test_add_units_puts_definitions_before_the_log_categories_and_refuses_unknowns(built):
    with zipfile.ZipFile(built / "ToraPlant.fmu") as archive:
        xml = archive.read("modelDescription.xml")
    tags = [child.tag for child in ElementTree.fromstring(xml)]
    assert tags.index("CoSimulation") < tags.index("UnitDefinitions") < tags.index("LogCategories")
    assert add_units(xml, EXPECTED["ToraPlant"]) == xml  # applied once, the same again
    with pytest.raises(UnitError, match="no_such_variable"):
        add_units(xml, {"no_such_variable": "m"})
    with pytest.raises(UnitError, match="furlong"):
        unit_definitions(["furlong"])
