"""The controller's contraction estimate: its meaning on a known iteration, and the
FMU's output against a hand computation from the CSV's deformed inputs."""

import math

import numpy as np
import pytest

from orchestrator.api import simulate

FLOOR = 1e-9  # the FMU's default contraction_floor


def _hand_estimate(frame, stride: int, floor: float = FLOOR) -> np.ndarray:
    """Per cycle k (row k+1): defined when cycles k, k-p, ..., k-2p were adaptive on the
    same axis (as a run of consecutive adaptive cycles of one axis)."""
    r = frame["controller.ddq_deformed"].to_numpy()[1:]
    on = frame["controller.adaptivity_on"].to_numpy()[1:].astype(bool)
    axis = frame["controller.active_axis"].to_numpy()[1:]
    expected = np.zeros(r.size)
    streak = 0
    for k in range(r.size):
        streak = (streak + 1 if k and axis[k] == axis[k - 1] else 1) if on[k] else 0
        if streak >= 2 * stride + 1:
            a, b, c = r[k - stride], r[k - 2 * stride], r[k - 3 * stride]
            denominator = (a - b) - (b - c)
            expected[k] = ((r[k] - a) - (a - b)) / denominator if abs(denominator) > floor else 0.0
    return expected


@pytest.mark.parametrize("algorithm, delay", [("gauss-seidel", 0), ("jacobi", 1)])
def test_the_fmu_output_matches_a_hand_computation(system_file, algorithm, delay):
    frame = simulate(system_file, stop_time=2.2, algorithm=algorithm,
                     parameters={"controller.response_delay": delay})
    expected = _hand_estimate(frame, delay + 1)
    measured = frame["controller.contraction"].to_numpy()[1:]
    assert np.count_nonzero(expected) > 1000  # most adaptive cycles give one
    assert np.array_equal(measured, expected)
    assert frame["controller.contraction"].iloc[0] == 0.0  # before the first cycle
    # In the q2 slot (from 2 s) the loop alternates: dG/dr near -0.97 at q1 = 0.
    axis = frame["controller.active_axis"].to_numpy()[1:]
    q2 = measured[(axis == 2) & (measured != 0.0)]
    if delay == 0:
        assert q2.size > 100 and -1.05 < float(np.median(q2[:100])) < -0.85


def test_no_estimate_without_adaptivity(system_file):
    frame = simulate(system_file, stop_time=1.0, parameters={"controller.adaptive": False})
    assert not frame["controller.contraction"].any()


def test_a_negative_floor_is_refused(system_file):
    from orchestrator.protocol import MasterError

    with pytest.raises(MasterError, match="contraction_floor"):
        simulate(system_file, stop_time=0.01, parameters={"controller.contraction_floor": -1.0})
    assert math.isfinite(FLOOR)
