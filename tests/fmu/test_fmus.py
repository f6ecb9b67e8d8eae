"""The built FMUs on their own: validation, packaging, fmpy simulate."""

import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from tests import oracle, sigmoids

MODELS = ("ToraPlant", "SsgfptController")


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validate_finds_no_problem(built, model):
    assert validate_fmu(str(built / f"{model}.fmu")) == []


def _top_level_modules(path):
    with zipfile.ZipFile(path) as archive:
        names = {n.split("/")[1] for n in archive.namelist() if n.startswith("resources/") and n.count("/") >= 1}
    return {n.removesuffix(".py") for n in names if n and n != "slavemodule.txt"}


def test_the_two_fmus_share_no_module_name(built):
    plant, controller = (_top_level_modules(built / f"{m}.fmu") for m in MODELS)
    assert plant and controller
    assert plant.isdisjoint(controller), plant & controller


@pytest.mark.parametrize("model", MODELS)
def test_fmu_code_imports_only_the_standard_library(built, model):
    with zipfile.ZipFile(built / f"{model}.fmu") as archive:
        ours = [n for n in archive.namelist() if n.endswith(".py") and "_pythonfmu/" not in n]
        for name in ours:
            text = archive.read(name).decode()
            for banned in ("numpy", "scipy", "pandas", "fmpy"):
                assert f"import {banned}" not in text and f"from {banned}" not in text, (name, banned)


def test_interfaces_follow_design_md(built):
    plant = {v.name: v for v in read_model_description(str(built / "ToraPlant.fmu")).modelVariables}
    for name in ["M", "L", "m", "Theta", "g", "q1_0", "q2_0", "q3_0", "dq1_0", "dq2_0", "dq3_0", "rtol", "atol"]:
        assert plant[name].causality == "parameter"
    assert {n for n, v in plant.items() if v.causality == "input"} == {"Q1", "Q2", "Q3"}
    assert {n for n, v in plant.items() if v.causality == "output"} == {
        f"{k}{i}" for k in ("q", "dq", "ddq") for i in (1, 2, 3)
    }
    controller = {v.name: v for v in read_model_description(str(built / "SsgfptController.fmu")).modelVariables}
    expected = "Lambda Kc Dc Jc Ac1 Ac2 Ac3 slot1 slot2 slot3 tau_na adaptive M_a L_a m_a Theta_a g_a response_delay".split()
    expected += [f"qN{i}_{p}" for i in (1, 2, 3) for p in ("offset", "amp", "omega", "phase")]
    for name in expected:
        assert controller[name].causality == "parameter", name
    assert controller["x_star"].causality == "calculatedParameter"
    assert controller["active_axis"].type == "Integer" and controller["adaptivity_on"].type == "Boolean"
    assert controller["response_delay"].type == "Integer" and controller["adaptive"].type == "Boolean"
    outputs = {n for n, v in controller.items() if v.causality == "output"}
    assert outputs == {"Q1", "active_axis", "adaptivity_on", "qN1", "qN2", "qN3", "ddq_des", "ddq_deformed",
                       "contraction"}


def test_plant_free_response_under_constant_torque_matches_an_independent_solution(built):
    result = simulate_fmu(
        str(built / "ToraPlant.fmu"), stop_time=2.0, output_interval=0.001, start_values={"Q1": 1.0}
    )
    phys = (5.0, 1.0, 2.0, 6.0, 9.81)

    def rhs(t, y):
        return [y[3], y[4], y[5], *oracle.tora_accel(y[0], y[3], 1.0, 0.0, 0.0, *phys)]

    reference = solve_ivp(rhs, (0, 2), [0.0] * 6, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=result["time"])
    for i, name in enumerate(["q1", "q2", "q3", "dq1", "dq2", "dq3"]):
        assert np.max(np.abs(result[name] - reference.y[i])) < 1e-6, name
    accelerations = np.array([oracle.tora_accel(q, dq, 1.0, 0.0, 0.0, *phys) for q, dq in zip(reference.y[0], reference.y[3])])
    assert np.max(np.abs(result["ddq1"] - accelerations[:, 0])) < 1e-6
    assert len(result) == 2001 and abs(result["q1"][-1]) > 0.1


def test_fmpy_simulate_command_line_runs_the_plant(built, tmp_path):
    """The documented command, in its own process (which must also exit cleanly)."""
    out = tmp_path / "plant.csv"
    command = [sys.executable, "-m", "fmpy", "simulate", str(built / "ToraPlant.fmu"), "--stop-time", "2",
               "--output-interval", "0.001", "--start-values", "Q1", "1", "--output-file", str(out)]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    lines = out.read_text().splitlines()
    assert lines[0].startswith('"time"') and len(lines) == 2002


def test_controller_runs_alone_under_fmpy(built):
    result = simulate_fmu(str(built / "SsgfptController.fmu"), stop_time=2.1, output_interval=0.001)
    # Plant at rest: cycle 0 asks for ddq_des = 2 Lambda dqN1(0) = 2.56 on q1, eq. (5).
    m, L, M = 3.0, 1.5, 7.5
    assert result["ddq_des"][1] == pytest.approx(2.56)
    assert result["Q1"][1] == pytest.approx((m * L * L - (m * L) ** 2 / (m + M)) * 2.56)
    assert result["active_axis"][1] == 1 and result["active_axis"][-1] == 2
    assert not result["adaptivity_on"][5] and result["adaptivity_on"][6]


def test_x_star_is_reported_as_a_calculated_parameter(built):
    """x* against an independent bisection of eq. (3) (tests/sigmoids.py), for a
    changed Kc and for the defaults, where it is the paper's Table 2 value: x* =
    1.435116 for Kc = 0.5, Dc = 0.6, Jc = 0.2 (six decimals, so within 5e-7)."""
    result = simulate_fmu(str(built / "SsgfptController.fmu"), stop_time=0.01, output_interval=0.001,
                          start_values={"Kc": 0.4}, output=["x_star"])
    assert result["x_star"][-1] == pytest.approx(sigmoids.bisect_fixed_point(0.4, 0.6, 0.2), abs=1e-14)
    default = simulate_fmu(str(built / "SsgfptController.fmu"), stop_time=0.01, output_interval=0.001, output=["x_star"])
    derived = sigmoids.bisect_fixed_point(0.5, 0.6, 0.2)
    assert derived == pytest.approx(1.435116, abs=5e-7)  # Table 2
    assert default["x_star"][0] == pytest.approx(derived, abs=1e-14)
