"""The Python plant's step control: its error estimate and its step-size rules.

At the default 1 ms communication step every step is one accepted Dormand-Prince
substep, so neither the error norm nor the step control changes any closed-loop
number: these tests look at them directly (the unit tier), and
tests/fmu/test_native_bit_identity.py compares them with the C plant at steps where
substeps are rejected.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import RK45, solve_ivp

from tests.plant import DormandPrince45, ToraDynamics

EXACT = dict(M=5.0, L=1.0, m=2.0, Theta=6.0, g=9.81)
STATE = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2]  # every component moving, none zero
FORCES = (1.5, 0.3, -0.7)


def _dynamics() -> ToraDynamics:
    return ToraDynamics(**EXACT)


def _reference_trial(dynamics, y, h, inputs, rtol, atol) -> tuple[np.ndarray, float]:
    """One Dormand-Prince step from scipy's RK45 tableau (not the plant's constants),
    and scipy's error norm: RMS of err_i / (atol + rtol max(|y_i|, |y_new_i|))."""

    def f(state):
        a1, a2, a3 = dynamics.accelerations(state[0], state[3], *inputs)
        return np.array([state[3], state[4], state[5], a1, a2, a3])

    y = np.array(y, dtype=float)
    stages = np.zeros((RK45.n_stages + 1, 6))
    stages[0] = f(y)
    for s in range(1, RK45.n_stages):
        stages[s] = f(y + h * RK45.A[s, :s] @ stages[:s])
    y_new = y + h * RK45.B @ stages[:-1]
    stages[-1] = f(y_new)
    error = h * RK45.E @ stages
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    return y_new, float(np.sqrt(np.mean((error / scale) ** 2)))


@pytest.mark.parametrize("rtol, atol", [(1e-10, 1e-12), (1e-6, 1e-3), (1e-3, 1e-9), (0.0, 1.0)])
@pytest.mark.parametrize("h", [0.3, 0.05, 0.007, 0.001])
def test_the_trial_step_and_its_error_norm_are_scipys(h, rtol, atol):
    """Per component, with the tolerances weighting each state by its own size."""
    dynamics = _dynamics()
    integrator = DormandPrince45(dynamics, rtol, atol)
    y_new, k7, norm = integrator._trial(STATE, integrator.derivative(STATE, FORCES), h, FORCES)
    expected_y, expected_norm = _reference_trial(dynamics, STATE, h, FORCES, rtol, atol)
    assert np.allclose(y_new, expected_y, rtol=1e-13, atol=1e-15)
    assert k7 == pytest.approx(integrator.derivative(y_new, FORCES), rel=1e-14)  # FSAL: the next first stage
    # 1e-4: at 1 ms and rtol 1e-10 the error is a few ulps of the state (summation order
    # shows); a wrong index or norm is off by percent or more.
    assert norm == pytest.approx(expected_norm, rel=1e-4)


def test_each_component_of_the_error_is_weighted_by_its_own_state():
    """One state far larger than the others: its rtol weight dominates only its own error."""
    dynamics = _dynamics()
    for big in range(6):
        y = list(STATE)
        y[big] = 1e6 if big < 3 else 50.0  # a position far away or a fast velocity
        integrator = DormandPrince45(dynamics, 1e-3, 1e-12)
        _, _, norm = integrator._trial(y, integrator.derivative(y, FORCES), 0.05, FORCES)
        _, expected = _reference_trial(dynamics, y, 0.05, FORCES, 1e-3, 1e-12)
        assert norm == pytest.approx(expected, rel=1e-7), big


def test_the_local_error_estimate_scales_as_h_to_the_fifth():
    integrator = DormandPrince45(_dynamics(), 1e-10, 1e-12)
    k1 = integrator.derivative(STATE, FORCES)
    steps = [0.1 / 2**i for i in range(6)]
    norms = [integrator._trial(STATE, k1, h, FORCES)[2] for h in steps]
    orders = [math.log2(a / b) for a, b in zip(norms, norms[1:])]
    print("observed orders of the error estimate:", orders)
    assert all(4.6 < order < 5.4 for order in orders), orders
    assert abs(orders[-1] - 5.0) < 0.1, orders  # the asymptotic regime


class ScriptEnd(Exception):
    """The scripted error norms are used up."""


class Scripted(DormandPrince45):
    """The real step control with error norms given in advance: records each trial h
    (and stops the step with ScriptEnd when the norms are used up)."""

    def __init__(self, norms):
        super().__init__(_dynamics(), 1e-10, 1e-12)
        self.norms = list(norms)
        self.trials: list[float] = []

    def _trial(self, y, k1, h, inputs):
        self.trials.append(h)
        if not self.norms:
            raise ScriptEnd
        return list(y), list(k1), self.norms.pop(0)


def test_step_sizes_follow_safety_exponent_and_the_factor_limits():
    integrator = Scripted([0.5, 1e-12, 3.0, 1e9, 0.3, 0.0, 0.25])
    integrator.step_size = 0.01
    with pytest.raises(ScriptEnd):
        integrator.advance_by(STATE, 10.0, FORCES)
    h = 0.01
    expected = [h]
    h *= 0.9 * 0.5 ** -0.2  # accepted: grows by safety * norm^(-1/5)
    expected.append(h)
    h *= 10.0  # accepted with a tiny norm: at most tenfold
    expected.append(h)
    h *= 0.9 * 3.0 ** -0.2  # rejected: shrinks by safety * norm^(-1/5)
    expected.append(h)
    h *= 0.2  # rejected badly: at most fivefold smaller
    expected.append(h)
    # accepted right after a rejection: the step does not grow (0.9 * 0.3^(-1/5) > 1)
    expected.append(h)
    h *= 10.0  # an exact step (norm 0) grows by the largest factor
    expected.append(h)
    h *= 0.9 * 0.25 ** -0.2
    expected.append(h)  # the proposal of the last accepted step, tried next
    assert integrator.trials == pytest.approx(expected, rel=1e-15)
    assert (integrator.substeps, integrator.rejected) == (7, 2)
    assert integrator.step_size == pytest.approx(h, rel=1e-15)  # remembered for the next call


def test_a_non_finite_trial_is_a_rejection_by_the_largest_factor():
    integrator = Scripted([math.inf, math.nan, 0.5])
    integrator.step_size = 0.04
    with pytest.raises(ScriptEnd):
        integrator.advance_by(STATE, 10.0, FORCES)
    assert integrator.trials[:3] == pytest.approx([0.04, 0.008, 0.0016], rel=1e-15)
    assert integrator.rejected == 2


def test_the_landing_step_is_shortened_and_keeps_the_larger_proposal():
    grown = 0.4 * 0.9 * 0.5 ** -0.2
    modest = Scripted([0.5, 0.5])  # the landing step's proposal (0.2 x 1.03) is smaller: kept 0.4 x 1.03
    modest.step_size = 0.4
    modest.advance_by(STATE, 0.6, FORCES)
    assert modest.trials == pytest.approx([0.4, 0.2], rel=1e-15)  # the second lands on 0.6
    assert modest.step_size == pytest.approx(grown, rel=1e-15)
    bold = Scripted([0.5, 1e-12])  # the landing step's proposal (0.2 x 10) is larger: taken
    bold.step_size = 0.4
    bold.advance_by(STATE, 0.6, FORCES)
    assert bold.trials == pytest.approx([0.4, 0.2], rel=1e-15)
    assert bold.step_size == pytest.approx(2.0, rel=1e-15)
    first = Scripted([0.5])  # no proposal yet: the whole step is tried, its proposal kept
    first.advance_by(STATE, 0.001, FORCES)
    assert first.trials == [0.001] and first.step_size == pytest.approx(0.001 * 0.9 * 0.5 ** -0.2, rel=1e-15)


def _free_motion_error(rtol: float, atol: float, reference) -> tuple[float, int, int]:
    """Largest error against the DOP853 reference over 2 s at a 0.1 s communication
    step (substeps of its own size), with the substep and rejection counts."""
    integrator = DormandPrince45(_dynamics(), rtol, atol)
    y, worst = list(STATE), 0.0
    for k in range(1, 21):
        y = integrator.advance_by(y, 0.1, FORCES, 0.1 * (k - 1))
        worst = max(worst, float(np.max(np.abs(np.array(y) - reference.y[:, k]))))
    return worst, integrator.substeps, integrator.rejected


def test_a_tighter_tolerance_is_never_less_accurate_than_a_looser_one():
    dynamics = _dynamics()

    def rhs(t, y):
        a1, a2, a3 = dynamics.accelerations(y[0], y[3], *FORCES)
        return [y[3], y[4], y[5], a1, a2, a3]

    times = np.linspace(0.0, 2.0, 21)
    reference = solve_ivp(rhs, (0.0, 2.0), STATE, method="DOP853", rtol=1e-13, atol=1e-14, t_eval=times)
    assert reference.success
    tolerances = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11]
    runs = [_free_motion_error(rtol, rtol * 1e-2, reference) for rtol in tolerances]
    for rtol, (error, substeps, rejected) in zip(tolerances, runs):
        print(f"rtol {rtol:.0e}: max error {error:.3e}, {substeps} substeps, {rejected} rejected")
    errors = [error for error, _, _ in runs]
    assert all(tight <= loose for loose, tight in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-9 < errors[0]
    for rtol, error in zip(tolerances, errors):  # the tolerance means something: within 1000x of it
        assert error < 1e3 * rtol * 10.0, (rtol, error)  # |y| stays below 10 here
    substeps = [count for _, count, _ in runs]
    assert all(a <= b for a, b in zip(substeps, substeps[1:])), substeps
    # Steps of a 5th-order error estimate: 10^5 x tighter costs about 10^(5/5) x the substeps.
    assert 5 < substeps[-1] / substeps[-6] < 20, substeps
    assert any(rejected for _, _, rejected in runs)
