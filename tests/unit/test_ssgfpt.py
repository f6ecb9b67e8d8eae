"""The SSGFPT map of eq. (3) and the deformation of eq. (2)."""

import math
import random

import pytest

from controller import Ssgfpt
from tests import sigmoids

#: Table 2 of the paper: Kc, Dc, Jc and the dependent x*, given to six decimals.
TABLE_2 = {"Kc": 0.5, "Dc": 0.6, "Jc": 0.2, "x_star": 1.435116}


@pytest.fixture
def paper():
    return Ssgfpt(0.5, 0.6, 0.2)


def test_fixed_point_matches_table_2_and_an_independent_bisection(paper):
    """Table 2 gives x* to six decimals (so within 5e-7); the bisection of eq. (3)
    written in tests/sigmoids.py gives it to the last bits."""
    independent = sigmoids.bisect_fixed_point(TABLE_2["Kc"], TABLE_2["Dc"], TABLE_2["Jc"])
    assert independent == pytest.approx(TABLE_2["x_star"], abs=5e-7)
    assert paper.x_star == pytest.approx(independent, abs=4e-16)
    assert paper.F(paper.x_star) == pytest.approx(paper.x_star, abs=1e-15)


def test_F_g_h_follow_eq_3_written_independently(paper):
    rng = random.Random(3)
    for Kc, Dc, Jc in [(0.5, 0.6, 0.2)] + [tuple(rng.uniform(0.01, 5.0) for _ in range(3)) for _ in range(20)]:
        map_ = Ssgfpt(Kc, Dc, Jc)
        for x in (-4.0, -1.0, -0.2, 0.0, 0.3, 1.435, 2.5, 6.0):
            assert map_.g(x) == pytest.approx(sigmoids.g(x, Kc), abs=1e-15)
            assert map_.h(x) == pytest.approx(sigmoids.h(x, Kc, Dc, Jc), abs=1e-14)
            assert map_.F(x) == pytest.approx(sigmoids.F(x, Kc, Dc, Jc), abs=1e-12)


def test_F_is_contractive_around_the_fixed_point(paper):
    """F'(x*) = g'(x*)/h'(x*) at the fixed point (F(x*) = x*): sech² x* over
    sech²((x* - Dc)/s), here from the independent x*."""
    x_star = sigmoids.bisect_fixed_point(0.5, 0.6, 0.2)
    s = sigmoids.stretch(0.5, 0.2)
    expected = (1 - math.tanh(x_star) ** 2) / (1 - math.tanh((x_star - 0.6) / s) ** 2)
    slope = paper.F_prime(paper.x_star)
    assert slope == pytest.approx(expected, rel=1e-12)
    assert slope == pytest.approx(0.29121, abs=5e-6)  # docs/design.md section 2 (five digits)
    for dx in (-0.5, -0.1, 0.1, 0.5):
        x = paper.x_star + dx
        assert abs(paper.F(x) - paper.x_star) < abs(x - paper.x_star)


def test_F_prime_matches_a_finite_difference(paper):
    for x in (-2.0, 0.0, 1.0, 1.435, 3.0):
        step = 1e-6
        numeric = (paper.F(x + step) - paper.F(x - step)) / (2 * step)
        assert paper.F_prime(x) == pytest.approx(numeric, rel=1e-6)


def test_h_inverse_inverts_h(paper):
    for x in (-3.0, -1.0, 0.0, 0.6, 2.0, 4.0):
        assert paper.h_inv(paper.h(x)) == pytest.approx(x, abs=1e-9)


def _limits(function) -> tuple[float, float]:
    """A monotonic sigmoid's limits at -inf and +inf (tanh saturates in floating point)."""
    return function(-1e3), function(1e3)


def test_g_range_lies_inside_h_range(paper):
    """Why F is defined on all of R: every g(x) has an h-preimage.  In closed form
    g maps onto (-1 - Kc, 1 - Kc) and h onto (-s - (Kc + Jc)/2, s - (Kc + Jc)/2)
    = (-1 - Kc - Jc, 1) with s = 1 + (Kc + Jc)/2; the first lies inside the second,
    strictly at both ends since Jc > 0 and Kc > 0.  The controller's g and h have
    those limits, for the paper's parameters and random ones."""
    rng = random.Random(7)
    cases = [(0.5, 0.6, 0.2)] + [(rng.uniform(1e-3, 20), rng.uniform(1e-3, 20), rng.uniform(1e-3, 20)) for _ in range(50)]
    for Kc, Dc, Jc in cases:
        map_ = Ssgfpt(Kc, Dc, Jc)
        half, s = (Kc + Jc) / 2, 1 + (Kc + Jc) / 2
        g_range, h_range = (-1 - Kc, 1 - Kc), (-s - half, s - half)
        assert h_range[0] < g_range[0] and g_range[1] < h_range[1], (Kc, Dc, Jc)
        assert _limits(map_.g) == pytest.approx(g_range, abs=1e-12)
        assert _limits(map_.h) == pytest.approx(h_range, abs=1e-12)
        for x in (-1e6, -20.0, 0.0, 20.0, 1e6):  # so F is finite everywhere, saturation included
            assert math.isfinite(map_.F(x))


def test_fixed_point_for_other_parameters():
    for kc, dc, jc in [(0.1, 0.1, 0.1), (1.0, 2.0, 0.5), (0.5, 0.6, 1e-3), (3.0, 0.2, 2.0)]:
        map_ = Ssgfpt(kc, dc, jc)
        assert map_.F(map_.x_star) == pytest.approx(map_.x_star, abs=1e-13)
        count = sigmoids.count_fixed_points(kc, dc, jc)  # (0.5, 0.6, 1e-3) has three
        assert len(map_.fixed_points()) == count
        if count == 1:
            assert map_.x_star == pytest.approx(sigmoids.bisect_fixed_point(kc, dc, jc), abs=1e-12)


def test_deformation_follows_eq_2_written_independently(paper):
    """r = F(Ac (f - r_des) + x*) + r_prev - x*, with F and x* from tests/sigmoids.py."""
    x_star = sigmoids.bisect_fixed_point(0.5, 0.6, 0.2)
    for ac, response, desired, previous in [(-0.75, 3.0, 2.56, 2.56), (-2.0, -1.0, 0.5, 0.1), (-2.0, 40.0, -3.0, 7.0)]:
        expected = sigmoids.F(ac * (response - desired) + x_star, 0.5, 0.6, 0.2) + previous - x_star
        assert paper.deform(ac, response, desired, previous) == pytest.approx(expected, abs=1e-12)


def test_deformation_keeps_the_input_when_the_response_is_on_target(paper):
    assert paper.deform(-2.0, response=3.0, desired=3.0, previous_input=1.25) == pytest.approx(1.25, abs=1e-15)


def test_deformation_iteration_solves_a_linear_response(paper):
    """Iterating eq. (2) on f(r) = 0.5 r + 1 drives f to the desired value."""
    desired, r = 2.0, 0.0
    for _ in range(200):
        r = paper.deform(-2.0, 0.5 * r + 1.0, desired, r)
    assert 0.5 * r + 1.0 == pytest.approx(desired, abs=1e-10)


@pytest.mark.parametrize("bad", [(0.0, 0.6, 0.2), (0.5, -1.0, 0.2), (0.5, 0.6, 0.0), (math.nan, 0.6, 0.2)])
def test_rejects_non_positive_parameters(bad):
    with pytest.raises(ValueError):
        Ssgfpt(*bad)
