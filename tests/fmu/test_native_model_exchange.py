"""ToraPlantNative as a Model Exchange FMU (FMI 2.0 and 3.0): six continuous states
with their derivatives declared, no event indicators, Q1..Q3 inputs; integrated by
fmpy's CVode it reproduces the co-simulation plant.

The plant's closed-loop reference sets are open-loop replays of an upright (unstable)
beam under the recorded torques: any difference between two integrators grows about
e^(3.7 t), so CVode at rtol 1e-10 stays within 1e-6 of the co-simulation reference
for the first 0.9 s only (then the gap is the instability's, and it shrinks as the
tolerance tightens).  The open-loop set ``hanging-beam/open-loop`` (the beam hanging,
torques varying every step) is reproduced within 1e-6 over its whole 5 s by the
command its readme shows."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv

from fmus.build import FMU_FOLDER, build_model
from fmus.toolkit.model_exchange import hold_inputs
from orchestrator.tora.references import OPEN_LOOP_MODE, OPEN_LOOP_SCENARIO
from tests.fmpy_cli import run_program
from tests.helpers import c_compiler

# They build native FMUs: the integration tier (see tests/conftest.py).
pytestmark = [pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs"),
              pytest.mark.integration, pytest.mark.fmu_build]
MODEL = "ToraPlantNative"
STATES = ["q1", "q2", "q3", "dq1", "dq2", "dq3"]
REFERENCE = FMU_FOLDER / MODEL / "references" / "independent" / "adaptive"
HANGING = FMU_FOLDER / MODEL / "references" / OPEN_LOOP_SCENARIO / OPEN_LOOP_MODE


@pytest.fixture(scope="module")
def plants(tmp_path_factory) -> dict[str, Path]:
    return {version: build_model("ToraPlantNative", tmp_path_factory.mktemp(f"me{version[0]}"), version=version,
                                references=False)
            for version in ("2.0", "3.0")}


@pytest.fixture(scope="module")
def held(tmp_path_factory) -> Path:
    return hold_inputs(REFERENCE / f"{MODEL}_in.csv", tmp_path_factory.mktemp("held") / "held.csv")


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_plant_declares_model_exchange(plants, version):
    description = read_model_description(str(plants[version]))
    assert description.modelExchange is not None and description.coSimulation is not None
    assert description.numberOfEventIndicators in (0, None)
    derivative_of = {u.variable.name: u.variable.derivative.name for u in description.derivatives}
    assert derivative_of == {**{f"dq{i}": f"q{i}" for i in (1, 2, 3)}, **{f"ddq{i}": f"dq{i}" for i in (1, 2, 3)}}
    states = [name for name in derivative_of.values()]
    assert states == STATES
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    assert inputs == ["Q1", "Q2", "Q3"]


def test_the_held_input_file_holds_each_value_over_its_step(held):
    rows = read_csv(str(held))
    original = read_csv(str(REFERENCE / f"{MODEL}_in.csv"))
    assert len(rows) == 2 * len(original) - 1
    assert np.array_equal(rows["time"][1::2], original["time"][1:])
    assert np.array_equal(rows["Q1"][1::2], original["Q1"][:-1])  # still the value of the step it ends
    assert np.array_equal(rows["Q1"][::2], original["Q1"])


def _at_reference_times(result, times):
    """The result's rows at the reference's times (fmpy adds a row at each event)."""
    index = np.minimum(np.searchsorted(result["time"], times), len(result) - 1)
    assert np.array_equal(result["time"][index], times)
    return result[index]


def _errors(result, reference) -> np.ndarray:
    rows = _at_reference_times(result, reference["time"])
    return np.max([np.abs(rows[q] - reference[q]) for q in ("q1", "q2", "q3")], axis=0)


def test_fmpy_cvode_follows_the_upright_set_for_the_first_second_only(plants, held, tmp_path):
    """The command on an upright (closed-loop) set, FMI 2.0, through fmpy's command
    line: within 1e-6 up to 0.9 s, beyond it from about 1 s on (the instability's gap,
    which is why the docs point to the hanging-beam set)."""
    out = tmp_path / "me.csv"
    command = [sys.executable, "-m", "fmpy", "simulate", str(plants["2.0"]), "--interface-type",
               "ModelExchange", "--solver", "CVode", "--relative-tolerance", "1e-10", "--input-file", str(held),
               "--stop-time", "5.0", "--output-interval", "0.001", "--output-file", str(out)]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    reference = read_csv(str(REFERENCE / f"{MODEL}_ref.csv"))
    errors = _errors(read_csv(str(out)), reference)
    assert errors[reference["time"] <= 0.9].max() < 1e-6
    first_beyond = reference["time"][np.argmax(errors > 1e-6)]
    assert 0.9 < first_beyond < 1.5, first_beyond
    assert errors[reference["time"] >= 2.0].min() > 1e-6


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_gap_after_the_first_second_is_the_solvers_and_shrinks_with_its_tolerance(plants, held, version):
    reference = read_csv(str(REFERENCE / f"{MODEL}_ref.csv"))
    window = reference[reference["time"] <= 2.0]
    inputs = read_csv(str(held))
    gaps = []
    for rtol in (1e-10, 1e-12):
        result = simulate_fmu(str(plants[version]), fmi_type="ModelExchange", solver="CVode",
                              relative_tolerance=rtol, input=inputs, stop_time=2.0, output_interval=0.001,
                              output=["q1", "q2", "q3"])
        gaps.append(_errors(result, window).max())
    assert gaps[1] < gaps[0] / 10, gaps
    assert gaps[1] < 1e-6


def _fenced_blocks(readme: Path) -> list[str]:
    return re.findall(r"^```\n(.*?)\n```$", readme.read_text(), flags=re.S | re.M)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_readme_command_reproduces_the_hanging_beam_set_over_five_seconds(plants, tmp_path, version):
    """The set readme's Model Exchange commands as a user types them (hold the input,
    fmpy simulate --interface-type ModelExchange --solver CVode), in a folder laid out
    as a checkout: q within 1e-6 of the co-simulation plant's _ref.csv at every row."""
    build = tmp_path / "out"
    (build / "fmi3").mkdir(parents=True)
    (build / f"{MODEL}.fmu").symlink_to(plants["2.0"])
    (build / "fmi3" / f"{MODEL}.fmu").symlink_to(plants["3.0"])
    (tmp_path / "fmus").symlink_to(FMU_FOLDER, target_is_directory=True)
    hold, simulate = _fenced_blocks(HANGING / "README.md")[1].splitlines()
    assert simulate.startswith(f"fmpy simulate out/{MODEL}.fmu --interface-type ModelExchange --solver CVode "
                               "--relative-tolerance 1e-10 --input-file held.csv")
    assert "--start-values q1_0 3.141592653589793" in simulate
    if version == "3.0":
        simulate = simulate.replace(f"out/{MODEL}.fmu", f"out/fmi3/{MODEL}.fmu")
    run_program([sys.executable, *hold.split()[1:]], tmp_path)
    run_program(simulate, tmp_path, timeout=600)
    reference = read_csv(str(HANGING / f"{MODEL}_ref.csv"))
    assert reference["time"][-1] >= 5.0
    assert np.abs(reference["q1"] - np.pi).max() > 0.2  # it swings
    errors = _errors(read_csv(str(tmp_path / f"{MODEL}_me.csv")), reference)
    assert errors.max() < 1e-6, errors.max()


def test_the_hanging_beam_set_holds_torques_that_vary_every_step():
    inputs = read_csv(str(HANGING / f"{MODEL}_in.csv"))
    for name in ("Q1", "Q2", "Q3"):
        assert np.abs(inputs[name]).max() > 0.2, name
        assert (np.diff(inputs[name]) != 0).mean() > 0.99, name
