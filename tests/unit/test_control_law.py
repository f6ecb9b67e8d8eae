"""One control cycle: pairing of response and deformed input, windows, limits."""

import math

import pytest

from controller import ControlLaw, ControllerParameters, CycleResult, InputError, ParameterError
from tests import sigmoids

H = 0.001
Q = (0.01, -0.02, 0.003)  # the measured positions of run_cycles; velocities are zero
LAMBDA, AC1, TAU_NA_CYCLES = 4.0, -0.75, 5  # Table 2: Λ, Ac for q1, τ_NA / δt
X_STAR = sigmoids.bisect_fixed_point(0.5, 0.6, 0.2)  # Table 2's Kc, Dc, Jc


def desired_q1(t: float, q1: float = Q[0], dq1: float = 0.0) -> float:
    """Eq. (8c) for qN1 = 0.4 sin 0.8t (the default nominal motion, docs/design.md section 5)."""
    e = 0.4 * math.sin(0.8 * t) - q1
    de = 0.32 * math.cos(0.8 * t) - dq1
    return -0.256 * math.sin(0.8 * t) + 2 * LAMBDA * de + LAMBDA**2 * e


def expected_inputs(n: int, response, delay: int = 0, dq1=lambda k: 0.0) -> list[float]:
    """r_k by hand: eq. (8c) in the τ_NA window, then eq. (2) with F and x* of
    tests/sigmoids.py, paired with r_{k-1-delay}."""
    r = []
    for k in range(n):
        desired = desired_q1(k * H, dq1=dq1(k))
        if k < max(TAU_NA_CYCLES, delay + 1):
            r.append(desired)
        else:
            deformed = sigmoids.F(AC1 * (response(k) - desired) + X_STAR, 0.5, 0.6, 0.2)
            r.append(deformed + r[k - 1 - delay] - X_STAR)
    return r


def run_cycles(params: ControllerParameters, n: int, response=lambda k: 0.3 * k, dq=lambda k: (0.0, 0.0, 0.0)):
    law = ControlLaw(params)
    results = []
    for k in range(n):
        out = law.cycle(k * H, Q, dq(k), (response(k), -response(k), 0.1), CycleResult())
        results.append(out)
    return law, results


def test_non_adaptive_mode_uses_the_desired_acceleration():
    _, results = run_cycles(ControllerParameters(adaptive=False), 50)
    assert all(not r.adaptivity_on and r.ddq_deformed == r.ddq_des for r in results)


def test_the_first_cycle_matches_the_worked_example():
    """docs/design.md, "A worked first cycle": plant at rest, ddq_des = 2 Λ qN1'(0) = 2.56,
    Q1 = I_a 2.56 with I_a = 3·1.5²·7.5/10.5 (Table 1's approximate model)."""
    out = ControlLaw(ControllerParameters()).cycle(0.0, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, CycleResult())
    assert out.ddq_des == pytest.approx(2.56, abs=1e-14) and out.ddq_deformed == out.ddq_des
    assert out.Q1 == pytest.approx(3 * 1.5**2 * 7.5 / 10.5 * 2.56, rel=1e-14)


def test_adaptivity_starts_after_tau_na_and_follows_eq_2():
    _, results = run_cycles(ControllerParameters(), 12)
    assert [r.adaptivity_on for r in results] == [False] * 5 + [True] * 7
    expected = expected_inputs(12, lambda k: 0.3 * k)
    assert [r.ddq_des for r in results] == pytest.approx([desired_q1(k * H) for k in range(12)], abs=1e-12)
    assert [r.ddq_deformed for r in results] == pytest.approx(expected, abs=1e-12)
    assert all(r.ddq_deformed != r.ddq_des for r in results[5:])  # it really deforms


def test_response_delay_pairs_with_the_older_input():
    _, results = run_cycles(ControllerParameters(response_delay=1), 12)
    expected = expected_inputs(12, lambda k: 0.3 * k, delay=1)
    assert [r.ddq_deformed for r in results] == pytest.approx(expected, abs=1e-12)
    assert expected != pytest.approx(expected_inputs(12, lambda k: 0.3 * k), abs=1e-6)  # the pairing matters


def test_adaptivity_waits_for_the_paired_input_to_exist():
    _, results = run_cycles(ControllerParameters(tau_na=0.0, response_delay=2), 5)
    assert [r.adaptivity_on for r in results] == [False, False, False, True, True]


def test_response_from_velocity_differences_ignores_acceleration_inputs():
    params = ControllerParameters(acc_from_velocity=True)
    law = ControlLaw(params)
    results = []
    for k in range(10):
        dq = (k * H * 1.0, 0.0, 0.0)  # dq1 grows at 1.0 rad/s^2
        results.append(law.cycle(k * H, Q, dq, (math.nan,) * 3, CycleResult()))
    expected = expected_inputs(10, lambda k: 1.0, dq1=lambda k: k * H * 1.0)
    assert [r.ddq_deformed for r in results] == pytest.approx(expected, rel=1e-9)


def test_torque_is_saturated_and_counted():
    law, results = run_cycles(ControllerParameters(Q1_max=0.5), 3)
    assert all(abs(r.Q1) == 0.5 and r.saturated for r in results)
    assert law.saturation_count == 3


def test_q3_law_near_the_horizontal_beam_stays_finite():
    law = ControlLaw(ControllerParameters(slot1=0.001, slot2=0.001, tau_na=0.0))
    out = law.cycle(0.0025, (math.pi / 2, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), CycleResult())
    assert out.active_axis == 3 and math.isfinite(out.Q1) and abs(out.Q1) <= law.params.Q1_max


def test_non_finite_input_is_named():
    law = ControlLaw(ControllerParameters())
    with pytest.raises(InputError, match="dq2 = nan"):
        law.cycle(0.0, (0.0, 0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 0.0, 0.0), CycleResult())


def test_rotation_of_axes_in_cycles():
    params = ControllerParameters(slot1=0.003, slot2=0.002, slot3=0.001, tau_na=0.0)
    _, results = run_cycles(params, 12)
    assert [r.active_axis for r in results] == [1, 1, 1, 2, 2, 3] * 2


@pytest.mark.parametrize(
    "change, name",
    [({"Lambda": 0.0}, "Lambda"), ({"slot2": 0.001}, "slot2"), ({"M_a": -1.0}, "M_a"), ({"Ac1": math.inf}, "Ac1")],
)
def test_bad_parameters_are_refused_by_name(change, name):
    with pytest.raises(ParameterError, match=name):
        ControlLaw(ControllerParameters(**change))
