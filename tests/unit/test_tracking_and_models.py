"""Nominal motion, the PD law (8c) and the approximate inverse models (5)-(7)."""

import math
import random

import pytest

from controller import ApproximateModel, SinusoidalMotion, desired_acceleration
from tests.plant import ToraDynamics


def test_nominal_derivatives_are_exact():
    motion = SinusoidalMotion(0.1, -0.3, 1.2, 0.4)
    step = 1e-5
    for t in (0.0, 0.7, 3.3):
        q, dq, ddq = motion.at(t)
        assert dq == pytest.approx((motion.at(t + step)[0] - motion.at(t - step)[0]) / (2 * step), rel=1e-8)
        assert ddq == pytest.approx((motion.at(t + step)[1] - motion.at(t - step)[1]) / (2 * step), rel=1e-7)
        assert q == pytest.approx(0.1 - 0.3 * math.sin(1.2 * t + 0.4))


def test_pd_law_is_eq_8c():
    assert desired_acceleration(4.0, 1.0, 0.5, -2.0, 0.75, 0.25) == pytest.approx(-2.0 + 8 * 0.25 + 16 * 0.25)


def test_pd_law_on_target_returns_the_nominal_acceleration():
    assert desired_acceleration(4.0, 0.3, -0.2, 1.5, 0.3, -0.2) == 1.5


@pytest.mark.parametrize("axis", [1, 2, 3])
def test_inverse_models_with_exact_parameters_invert_the_exact_plant(axis):
    """With a_i = exact values, eq. (5)/(6)/(7) gives the Q1 that yields the desired acceleration."""
    model = ApproximateModel(5.0, 1.0, 2.0, 6.0, 9.81)
    plant = ToraDynamics(5.0, 1.0, 2.0, 6.0, 9.81)
    rng = random.Random(axis)
    for _ in range(200):
        q1, dq1, wanted = rng.uniform(-1.2, 1.2), rng.uniform(-3, 3), rng.uniform(-5, 5)
        torque = model.torque(axis, q1, dq1, wanted)
        realized = plant.accelerations(q1, dq1, torque, 0.0, 0.0)[axis - 1]
        assert realized == pytest.approx(wanted, rel=1e-9, abs=1e-9)


def test_approximate_model_overestimates_by_design():
    """The paper's 1.5x model asks for more torque than the exact plant needs on q1."""
    exact = ApproximateModel(5.0, 1.0, 2.0, 6.0, 9.81).torque(1, 0.0, 0.0, 1.0)
    approx = ApproximateModel(7.5, 1.5, 3.0, 9.0, 14.715).torque(1, 0.0, 0.0, 1.0)
    assert approx / exact > 2.0
