"""The controller's contraction estimate: its meaning on a known iteration, and the
FMU's output against a hand computation from the CSV's deformed inputs."""

import math

import numpy as np
import pytest

from controller.law import contraction_estimate
from controller.ssgfpt import Ssgfpt
from orchestrator.api import simulate

FLOOR = 1e-9  # the FMU's default contraction_floor


def test_the_estimate_of_a_linear_response_is_one_plus_f_prime_ac_slope():
    """For a static response f(r) = s r + b the iteration's slope at its fixed point is
    1 + F'(x*) Ac s; F' here by a central difference, not the module's F_prime."""
    ssgfpt = Ssgfpt(0.5, 0.6, 0.2)
    h = 1e-6
    slope_F = (ssgfpt.F(ssgfpt.x_star + h) - ssgfpt.F(ssgfpt.x_star - h)) / (2 * h)
    for gain, s in ((-0.75, 3.375), (-2.0, 3.375), (-2.0, 2.25)):
        desired, r = 1.0, [0.0]
        for _ in range(400):
            response = s * r[-1] + 0.3
            r.append(ssgfpt.deform(gain, response, desired, r[-1]))
            step = r[-1] - r[-2]
            if abs(step) < 1e-7:
                break
        estimate = contraction_estimate(r[-1], r[-2], r[-3], r[-4], FLOOR)
        assert estimate == pytest.approx(1.0 + slope_F * gain * s, abs=2e-3)


def test_a_tiny_denominator_gives_zero_and_the_arithmetic_is_as_documented():
    assert contraction_estimate(1.0, 1.0, 1.0, 1.0, FLOOR) == 0.0
    assert contraction_estimate(1.0 + 1e-10, 1.0, 1.0, 1.0 - 1e-10, FLOOR) == 0.0
    # ((r - a) - (a - b)) / ((a - b) - (b - c)) with r, a, b, c = 4, 2, 1, 1: (2 - 1)/(1 - 0)
    assert contraction_estimate(4.0, 2.0, 1.0, 1.0, FLOOR) == 1.0
    assert contraction_estimate(0.0, 2.0, 1.0, 1.0, FLOOR) == -3.0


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
