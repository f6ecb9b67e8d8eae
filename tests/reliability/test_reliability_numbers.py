"""Numbers the user gives are read strictly everywhere (orchestrator/literals.py): no
``1_0``, no Arabic-Indic or full-width digits, and an Integer is an integer literal
(``2.0``, ``1e0`` and ``2.5`` are refused) at the command line, in an SSP's bindings and
through the Python API; ``--unconnected`` takes only a connected input; an FMU's own
reason for refusing fmi2Instantiate (a wrong GUID) reaches the one-line error.  (The
grammar on its own: tests/unit/test_number_grammar.py.)"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.protocol import MasterError
from orchestrator.session import simulate
from orchestrator.ssp import BoundValue, ComponentSpec, SystemSpec, write_ssp
from tests.cli_runs import cli as _cli
from tests.cli_runs import one_line_exit_2 as _one_line_exit_2

# -- the parser ------------------------------------------------------------------------------------


# -- options: refused while parsing, in one line, no FMU needed --------------------------------------------


# -- --set, SSP bindings and the API -------------------------------------------------------------------

def _run(system: Path, tmp_path: Path, capsys, *more: str) -> tuple[int, str]:
    return _cli(["run", "--system", str(system), "--stop-time", "0.01", "--output", str(tmp_path / "r.csv"),
                 "--no-progress", *more], capsys)


@pytest.mark.parametrize("assignment", ["plant.m=1_0", "plant.m=\u0663", "plant.m=\uff11.\uff15",
                                        "controller.response_delay=2.0", "controller.response_delay=1e0",
                                        "controller.response_delay=2.5"])
def test_set_refuses_a_malformed_number(system_file, tmp_path, capsys, assignment):
    name, value = assignment.split("=")
    code, err = _run(system_file, tmp_path, capsys, "--set", assignment)
    _one_line_exit_2(code, err, f"{name}: {value!r} is not")


def test_set_takes_an_integer_literal(system_file, tmp_path, capsys):
    assert _run(system_file, tmp_path, capsys, "--set", "controller.response_delay=1", "--set", "plant.m=2.5e0")[0] == 0


def _bound_system(built: Path, tmp_path: Path, instance: str, variable: str, value: BoundValue) -> Path:
    model = {"plant": "ToraPlant", "controller": "SsgfptController"}[instance]
    return write_ssp(tmp_path / f"bound_{value.ssp_type}.ssp", SystemSpec(
        "Bound", [ComponentSpec(instance, built / f"{model}.fmu", {variable: value})], [], step_size=0.001))


@pytest.mark.parametrize("instance, variable, value", [
    ("plant", "m", BoundValue("1_0", "Real")),
    ("plant", "m", BoundValue("\uff12", "Real")),
    ("controller", "response_delay", BoundValue("2.0", "Integer")),
    ("controller", "response_delay", BoundValue("1e0", "Integer")),
    ("controller", "response_delay", BoundValue("2.5", "Integer")),
])
def test_an_ssp_binding_with_a_malformed_number_is_refused(built, tmp_path, capsys, instance, variable, value):
    system = _bound_system(built, tmp_path, instance, variable, value)
    code, err = _run(system, tmp_path, capsys)
    _one_line_exit_2(code, err, f"{instance}.{variable}: {str(value)!r} is not")


def test_an_ssp_integer_binding_as_an_integer_literal_is_taken(built, tmp_path, capsys):
    system = _bound_system(built, tmp_path, "controller", "response_delay", BoundValue("1", "Integer"))
    assert _run(system, tmp_path, capsys)[0] == 0


def test_an_ssp_stop_time_with_a_malformed_number_is_refused_by_the_schema(system_file, tmp_path, capsys):
    bad = tmp_path / "bad_experiment.ssp"
    with zipfile.ZipFile(system_file) as source, zipfile.ZipFile(bad, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                data, count = re.subn(rb'stopTime="[^"]*"', b'stopTime="3_0"', data)
                assert count == 1
            target.writestr(item, data)
    code, err = _cli(["run", "--system", str(bad), "--output", str(tmp_path / "r.csv"), "--no-progress"], capsys)
    # the SSP 1.0 schema (xs:double) refuses it before orchestrator.ssp reads it strictly
    _one_line_exit_2(code, err, "'stopTime': '3_0' is not a valid value of the atomic type 'xs:double'")


@pytest.mark.parametrize("options, expected", [
    ({"stop_time": "1_0"}, "stop time: '1_0' is not a number"),
    ({"step_size": "\u0660.001"}, "step size: '\u0660.001' is not a number"),
    ({"output_interval": "0.0\uff11"}, "output interval: '0.0\uff11' is not a number"),
    ({"parameters": {"plant.m": "1_0"}}, "plant.m: '1_0' is not a number"),
    ({"parameters": {"controller.response_delay": 2.0}}, "controller.response_delay: 2.0 is not an Integer"),
    ({"parameters": {"controller.response_delay": "2.0"}}, "controller.response_delay: '2.0' is not an Integer"),
    ({"parameters": {"controller.response_delay": "1e0"}}, "controller.response_delay: '1e0' is not an Integer"),
    ({"parameters": {"controller.response_delay": 2.5}}, "controller.response_delay: 2.5 is not an Integer"),
])
def test_the_api_refuses_a_malformed_number(system_file, options, expected):
    with pytest.raises(MasterError, match=re.escape(expected)):
        simulate(system_file, **{"stop_time": 0.01, **options})


def test_the_api_takes_integers_as_python_ints(system_file):
    frame = simulate(system_file, stop_time=0.01, parameters={"controller.response_delay": np.int64(1)})
    assert len(frame) == 11


# -- --unconnected ------------------------------------------------------------------------------------

@pytest.mark.parametrize("target, expected", [
    ("plant.q1", "plant.q1 is an output, not an input"),
    ("controller.Lambda", "controller.Lambda is a parameter, not an input"),
    ("controller.nope", "has no variable 'nope'"),
    ("nobody.q1", "there is no instance 'nobody'"),
])
def test_unconnected_takes_only_a_connected_input(system_file, tmp_path, capsys, target, expected):
    code, err = _run(system_file, tmp_path, capsys, "--unconnected", target)
    _one_line_exit_2(code, err, f"--unconnected {target}: ", expected)


def test_unconnected_refuses_an_input_nothing_feeds(system_file):
    from orchestrator.session import refuse_bad_unconnected

    with pytest.raises(MasterError, match=r"no connection feeds controller\.ddq1 \(it is unconnected already\)"):
        refuse_bad_unconnected(["controller.ddq1"], [("controller", system_file.parent / "SsgfptController.fmu")],
                               [], [], "x.ssp")


def test_unconnected_takes_a_connected_input(system_file, tmp_path, capsys):
    code, err = _run(system_file, tmp_path, capsys, "--unconnected", "controller.ddq1")
    assert code == 0, err


# -- the FMU's own reason ----------------------------------------------------------------------------

def test_a_wrong_guid_shows_the_fmus_own_message(built, system_file, tmp_path, capsys):
    source = built / "ToraPlantNative.fmu"
    assert source.exists(), "the native plant is built with the default system (a C compiler is required)"
    wrong = tmp_path / "WrongGuid.fmu"
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(wrong, "w", zipfile.ZIP_DEFLATED) as copy:
        for item in original.infolist():
            data = original.read(item)
            if item.filename == "modelDescription.xml":
                data, count = re.subn(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', data,
                                      count=1)
                assert count == 1
            copy.writestr(item, data)
    code, err = _run(system_file, tmp_path, capsys, "--plant", str(wrong))
    _one_line_exit_2(code, err, "plant: fmi2Instantiate failed: wrong GUID: this binary belongs to ToraPlantNative")
