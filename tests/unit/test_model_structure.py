"""The one ModelStructure / LogCategories writer (fmus/toolkit/model_structure.py) that the
native and the pythonfmu builders share: its InitialUnknowns rule, and the optional
``dependencies`` an output may declare (FMI 2.0 indices, FMI 3.0 value references),
valid against both schemas."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description

from fmus.toolkit import native_description, pythonfmu_compat
from fmus.toolkit.model_structure import LOG_CATEGORIES, StructureError, write_model_structure


def _variable(name: str, causality: str, variability: str | None = None, start: float | None = None, **extra):
    return dict(name=name, type="Real", causality=causality, variability=variability, description=name,
                unit="", start=start, **extra)


@dataclass
class _Sensor:
    """A small native FMU: two inputs, an output that depends on one, one on none."""

    model_identifier: str = "Sensor"
    description: str = "a sensor"
    default_experiment: dict = field(default_factory=lambda: {"startTime": 0.0, "stopTime": 1.0})
    derivatives: dict = field(default_factory=dict)

    def sources_for(self, fmi_version: str) -> tuple[Path, ...]:
        return (Path("sensor.c"),)


SENSOR_VARIABLES = [
    _variable("gain", "parameter", "fixed", 2.0),
    _variable("x", "input", "continuous", 0.0),
    _variable("y", "input", "continuous", 0.0),
    _variable("measured", "output", "continuous", dependencies=["x"], dependenciesKind=["dependent"]),
    _variable("offset", "output", "continuous", dependencies=[]),
    _variable("both", "output", "continuous"),
]


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_declared_output_dependencies_are_written_and_valid(tmp_path, version):
    xml = native_description.model_description(SENSOR_VARIABLES, "{0}", _Sensor(), version)
    root = ElementTree.fromstring(xml)
    if version == "2.0":
        outputs = root.findall("ModelStructure/Outputs/Unknown")
        assert [u.get("index") for u in outputs] == ["4", "5", "6"]
        assert outputs[0].get("dependencies") == "2"  # x is the 2nd ScalarVariable
    else:
        outputs = root.findall("ModelStructure/Output")
        assert [u.get("valueReference") for u in outputs] == ["3", "4", "5"]
        assert outputs[0].get("dependencies") == "1"  # x's value reference
    assert outputs[0].get("dependenciesKind") == "dependent"
    assert outputs[1].get("dependencies") == "" and outputs[1].get("dependenciesKind") is None  # on nothing
    assert outputs[2].get("dependencies") is None  # undeclared: on everything
    path = tmp_path / "modelDescription.xml"
    path.write_bytes(xml)
    description = read_model_description(str(path), validate=True)  # the standard's schema
    declared = {u.variable.name: None if u.dependencies is None else [d.name for d in u.dependencies]
                for u in description.outputs}
    assert declared == {"measured": ["x"], "offset": [], "both": None}


@pytest.mark.parametrize("dependencies, kinds, problem", [
    (["gain"], None, "depends on 'gain': not an input or a state"),
    (["z"], None, "depends on 'z': not an input or a state"),
    (["x"], ["dependent", "fixed"], "needs one of"),
    (["x"], ["sometimes"], "needs one of"),
])
def test_a_dependency_an_output_cannot_have_is_refused_in_one_line(dependencies, kinds, problem):
    variables = [*SENSOR_VARIABLES[:3], _variable("measured", "output", dependencies=dependencies,
                                                  dependenciesKind=kinds)]
    with pytest.raises(StructureError, match=problem) as refused:
        write_model_structure(ElementTree.Element("fmiModelDescription"), variables, {}, "2.0")
    assert "\n" not in str(refused.value)


def test_initial_unknowns_rule():
    """Outputs and state derivatives unless initial="exact", and every calculated parameter."""
    variables = [_variable("p", "calculatedParameter", "fixed"), _variable("x", "local", "continuous"),
                 _variable("dx", "local", "continuous"), _variable("y", "output", "continuous", initial="exact"),
                 _variable("z", "output", "continuous")]
    root = ElementTree.Element("fmiModelDescription")
    write_model_structure(root, variables, {"dx": "x"}, "2.0")
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == ["1", "3", "5"]
    assert [u.get("index") for u in root.find("ModelStructure/Derivatives")] == ["3"]
    write_model_structure(root, variables, {"dx": "x"}, "3.0", value_references=[10, 11, 12, 13, 14])
    assert len(root.findall("ModelStructure")) == 1  # replaced, not added
    assert [u.get("valueReference") for u in root.findall("ModelStructure/InitialUnknown")] == ["10", "12", "14"]


def test_the_pythonfmu_descriptions_get_the_same_log_categories_and_rule():
    from pythonfmu import Fmi2Slave

    assert Fmi2Slave.log_categories == LOG_CATEGORIES  # so the rewrite keeps pythonfmu's bytes
    xml = b"""<fmiModelDescription fmiVersion="2.0"><CoSimulation modelIdentifier="m"/>
      <DefaultExperiment/><ModelVariables>
      <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
      <ScalarVariable name="y" valueReference="1" causality="output" initial="exact"><Real start="0"/></ScalarVariable>
      <ScalarVariable name="z" valueReference="2" causality="output"><Real/></ScalarVariable>
      </ModelVariables><ModelStructure><Outputs><Unknown index="2"/><Unknown index="3"/></Outputs></ModelStructure>
      </fmiModelDescription>"""
    root = ElementTree.fromstring(pythonfmu_compat.complete_model_structure(xml))
    assert [child.tag for child in root] == ["CoSimulation", "LogCategories", "DefaultExperiment", "ModelVariables",
                                             "ModelStructure"]
    assert {c.get("name"): c.get("description") for c in root.find("LogCategories")} == LOG_CATEGORIES
    assert [u.get("index") for u in root.find("ModelStructure/Outputs")] == ["2", "3"]
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == ["3"]
