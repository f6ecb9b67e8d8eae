"""The SSGFPT map of eq. (3) and the deformation of eq. (2)."""

import math

import pytest

from controller import Ssgfpt


@pytest.fixture
def paper():
    return Ssgfpt(0.5, 0.6, 0.2)


def test_fixed_point_matches_table_2(paper):
    assert paper.x_star == pytest.approx(1.435116, abs=5e-7)
    assert paper.F(paper.x_star) == pytest.approx(paper.x_star, abs=1e-15)


def test_F_is_contractive_around_the_fixed_point(paper):
    slope = paper.F_prime(paper.x_star)
    assert slope == pytest.approx(0.291, abs=1e-3)  # docs/design.md section 2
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


def test_g_range_lies_inside_h_range(paper):
    """Why F is defined on all of R: every g(x) has an h-preimage."""
    for x in (-1e6, -20.0, 0.0, 20.0, 1e6):
        assert math.isfinite(paper.F(x))


def test_fixed_point_for_other_parameters():
    for kc, dc, jc in [(0.1, 0.1, 0.1), (1.0, 2.0, 0.5), (0.5, 0.6, 1e-3), (3.0, 0.2, 2.0)]:
        map_ = Ssgfpt(kc, dc, jc)
        assert map_.F(map_.x_star) == pytest.approx(map_.x_star, abs=1e-13)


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
