"""ToraPlantNative as a Model Exchange FMU (FMI 2.0 and 3.0): six continuous states
with their derivatives declared, no event indicators, Q1..Q3 inputs; integrated by
fmpy's CVode it reproduces the co-simulation plant.

The plant's reference sets are open-loop runs of an upright (unstable) beam under the
recorded torques: any difference between two integrators grows about e^(3.7 t), so
CVode at rtol 1e-10 stays within 1e-6 of the co-simulation reference for the first
0.9 s (then the gap is the instability's, and it shrinks as the tolerance tightens);
the hanging beam (q1 = pi, stable) is reproduced within 1e-6 over 5 s."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv

from fmus.native_build import FMU_FOLDER, build_native_plant
from fmus.native_variants import hold_inputs
from tests.helpers import c_compiler

# They build native FMUs: the integration tier (see tests/conftest.py).
pytestmark = [pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs"),
              pytest.mark.integration, pytest.mark.fmu_build]
MODEL = "ToraPlantNative"
STATES = ["q1", "q2", "q3", "dq1", "dq2", "dq3"]
REFERENCE = FMU_FOLDER / MODEL / "references" / "independent" / "adaptive"


@pytest.fixture(scope="module")
def plants(tmp_path_factory) -> dict[str, Path]:
    return {version: build_native_plant(tmp_path_factory.mktemp(f"me{version[0]}"), version=version)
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


def test_fmpy_cvode_reproduces_the_cosimulation_reference(plants, held, tmp_path):
    """The README's command, FMI 2.0, through fmpy's command line."""
    out = tmp_path / "me.csv"
    command = [sys.executable, "-m", "fmpy", "simulate", str(plants["2.0"]), "--interface-type",
               "ModelExchange", "--solver", "CVode", "--relative-tolerance", "1e-10", "--input-file", str(held),
               "--stop-time", "5.0", "--output-interval", "0.001", "--output-file", str(out)]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    reference = read_csv(str(REFERENCE / f"{MODEL}_ref.csv"))
    errors = _errors(read_csv(str(out)), reference)
    early = reference["time"] <= 0.9
    assert errors[early].max() < 1e-6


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


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_hanging_beam_over_five_seconds(plants, tmp_path, version):
    step = 0.01
    times = np.arange(0.0, 5.0 + step / 2, step)
    staircase = np.array([(t, 2.0 * math.sin(2.0 * t), 0.3, -0.5) for t in times],
                         dtype=[("time", float), ("Q1", float), ("Q2", float), ("Q3", float)])
    path = tmp_path / "stairs.csv"
    with open(path, "w") as handle:
        handle.write('"time","Q1","Q2","Q3"\n')
        for row in staircase:
            handle.write(",".join(repr(float(x)) for x in row) + "\n")
    start = {"q1_0": math.pi}
    cosimulation = simulate_fmu(str(plants[version]), fmi_type="CoSimulation", input=staircase, stop_time=5.0,
                                step_size=step, output_interval=step, start_values=start, output=STATES)
    exchange = simulate_fmu(str(plants[version]), fmi_type="ModelExchange", solver="CVode",
                            relative_tolerance=1e-10, input=read_csv(str(hold_inputs(path, tmp_path / "held.csv"))),
                            stop_time=5.0, output_interval=step, start_values=start, output=STATES)
    rows = _at_reference_times(exchange, cosimulation["time"])
    assert np.abs(cosimulation["q1"] - math.pi).max() > 0.1  # it swings
    for q in ("q1", "q2", "q3"):
        assert np.abs(rows[q] - cosimulation[q]).max() < 1e-6, q
