"""The contraction estimate's arithmetic, on made-up responses (no FMU)."""

import pytest

from controller.law import contraction_estimate
from controller.ssgfpt import Ssgfpt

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
