"""The closed loop through the built FMUs and the master, against the independent
oracle (tests/oracle.py: scipy DOP853 plant, controller written from docs/design.md)."""

import numpy as np
import pytest

from orchestrator.api import simulate
from orchestrator.tora.metrics import cycle_table
from tests import oracle

STOP = 6.0  # one full rotation of the slots and the start of the next


def _oracle_frame(algorithm, overrides, stop=STOP):
    cp, pp = dict(oracle.CONTROLLER_DEFAULTS), dict(oracle.PLANT_DEFAULTS)
    for name, value in overrides.items():
        instance, variable = name.split(".", 1)
        table = cp if instance == "controller" else pp
        table[variable] = oracle.parse_value(table[variable], str(value))
    rows, _ = oracle.simulate(cp, pp, stop, 0.001, algorithm)
    names = ["time"] + [f"controller.{c}" for c in oracle.CTRL_COLS] + [f"plant.{c}" for c in oracle.PLANT_COLS]
    return {name: np.array([float(r[i]) for r in rows]) for i, name in enumerate(names)}


def _compare(ours, reference):
    assert len(ours) == len(reference["time"])
    assert np.array_equal(ours["time"].to_numpy(), reference["time"])
    for name in ("plant.q1", "plant.q2", "plant.q3"):
        assert np.max(np.abs(ours[name].to_numpy() - reference[name])) < 1e-8, name
    assert np.max(np.abs(ours["controller.Q1"].to_numpy() - reference["controller.Q1"])) < 1e-6
    for name in ("controller.active_axis", "controller.adaptivity_on"):
        assert np.array_equal(ours[name].to_numpy(), reference[name]), name


CASES = {
    "default": ("gauss-seidel", {}),
    "jacobi, delay-aware": ("jacobi", {"controller.response_delay": 1}),
    "non-adaptive": ("gauss-seidel", {"controller.adaptive": "false"}),
    "many parameters": (
        "gauss-seidel",
        {
            "controller.Lambda": 5.0,
            "controller.Ac1": -0.5,
            "controller.Ac3": -1.5,
            "controller.slot1": 1.5,
            "controller.slot3": 1.25,
            "controller.tau_na": 0.01,
            "controller.M_a": 6.0,
            "controller.g_a": 12.0,
            "controller.qN1_amp": 0.3,
            "controller.qN2_phase": 0.5,
            "controller.qN3_offset": 0.05,
            "controller.Kc": 0.4,
            "plant.m": 2.2,
            "plant.q1_0": 0.05,
            "plant.dq3_0": 0.02,
        },
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_closed_loop_equals_the_independent_oracle(system_file, case):
    algorithm, overrides = CASES[case]
    ours = simulate(system_file, stop_time=STOP, algorithm=algorithm, parameters=overrides)
    _compare(ours, _oracle_frame(algorithm, overrides))


def test_adaptive_control_tracks_its_own_slots_better_than_the_model_alone(system_file):
    """The paper's result in miniature: errors at the end of the q1 and q2 slots."""
    errors = {}
    for adaptive in (True, False):
        frame = simulate(system_file, stop_time=STOP, parameters={"controller.adaptive": adaptive})
        table = cycle_table(frame)
        ends = {1: 1999, 2: 3999}  # last cycles of the first q1 and q2 slots
        errors[adaptive] = {axis: abs(table.error(axis)[k]) for axis, k in ends.items()}
    for axis in (1, 2):
        assert errors[True][axis] * 20 < errors[False][axis]


def test_jacobi_with_naive_pairing_chatters(system_file):
    """docs/design.md section 3 ("Why the pairing matters"): pairing the response with r_{k-1} under Jacobi excites the q2 loop."""
    variation = {}
    for delay in (0, 1):
        frame = simulate(system_file, stop_time=STOP, algorithm="jacobi", parameters={"controller.response_delay": delay})
        variation[delay] = np.sum(np.abs(np.diff(frame["controller.Q1"].to_numpy())))
    assert variation[0] > 3 * variation[1]
