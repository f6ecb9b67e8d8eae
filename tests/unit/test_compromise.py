"""The compromise controller's law without FMUs: its target against brute force, its
adaptivity window, its memory, its refusals; and the comparison's claim logic."""

import math
import random

import numpy as np
import pytest

from controller import (
    ApproximateModel,
    CompromiseLaw,
    CompromiseParameters,
    CompromiseResult,
    CompromiseTarget,
    InputError,
    ParameterError,
)
from orchestrator.tora.comparison import VARIANTS, comparison_claim
from tests import oracle_compromise


def _random_problem(rng: random.Random, regime: str):
    """Weights, approximate model, measured state and nominal motions (as sinusoids)."""
    if regime == "convex":
        weights = (rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0), rng.uniform(0.0, 2.0))
    else:  # a heavy cart weight: the cost can have several local minima
        weights = (rng.uniform(0.02, 0.1), rng.uniform(0.02, 0.1), rng.uniform(3.0, 10.0))
    model = {"M_a": rng.uniform(1.0, 10.0), "L_a": rng.uniform(0.5, 2.0), "m_a": rng.uniform(0.5, 5.0)}
    q = tuple(rng.uniform(-1.0, 1.0) for _ in range(3))
    dq = tuple(rng.uniform(-1.0, 1.0) for _ in range(3))
    motions = [(rng.uniform(-0.5, 0.5), rng.uniform(0.3, 2.0), rng.uniform(0.0, 6.3)) for _ in range(3)]
    return weights, model, q, dq, motions


def _nominal(motions, t):
    """(qN, qN', qN'') of amp sin(omega t + phase) per axis."""
    return tuple(
        (a * math.sin(w * t + f), a * w * math.cos(w * t + f), -a * w * w * math.sin(w * t + f)) for a, w, f in motions
    )


def _target(weights, model) -> CompromiseTarget:
    return CompromiseTarget.of_model(weights, ApproximateModel(model["M_a"], model["L_a"], model["m_a"], 1.0, 9.81))


@pytest.mark.parametrize("regime", ["convex", "non-convex"])
def test_target_is_the_minimum_of_a_dense_grid_search(regime):
    rng = random.Random(20161)
    several_minima = 0
    for _ in range(100):
        weights, model, q, dq, motions = _random_problem(rng, regime)
        p = dict(zip(("w1", "w2", "w3"), weights), **model)
        nominal = _nominal(motions, rng.uniform(0.0, 30.0))
        positions = tuple(n[0] for n in nominal)
        ours = _target(weights, model).solve(nominal, q, dq)[0]
        grid_best, grid = oracle_compromise.grid_target(p, positions, q, dq, 0.0, -12.0, 12.0, 120_001)
        costs = oracle_compromise.predicted_cost(p, grid, positions, q, dq)
        interior = (costs[1:-1] < costs[:-2]) & (costs[1:-1] <= costs[2:])
        several_minima += int(np.count_nonzero(interior) > 1)
        ours_cost = oracle_compromise.predicted_cost(p, ours, positions, q, dq)
        assert ours_cost <= float(np.min(costs)) + 1e-12, (weights, model, q, dq, ours, grid_best)
        if regime == "convex":  # one minimum: the same point, to the grid's spacing
            assert abs(ours - grid_best) <= 2e-4, (ours, grid_best)
    if regime == "non-convex":
        assert several_minima >= 50, several_minima  # the search for every local minimum was exercised


def test_target_rate_and_acceleration_follow_the_moving_minimum():
    """x*' and x*'' against central differences of brute-force minima at t ± δ (nominal
    motion there, positions the measured momenta predict there)."""
    rng = random.Random(7)
    delta = 1e-3
    for _ in range(60):
        weights, model, q, dq, motions = _random_problem(rng, "convex")
        p = dict(zip(("w1", "w2", "w3"), weights), **model)
        t = rng.uniform(0.0, 30.0)
        x, rate, acceleration = _target(weights, model).solve(_nominal(motions, t), q, dq)
        before, now, after = (
            oracle_compromise.brute_force_target(p, tuple(n[0] for n in _nominal(motions, t + tau)), q, dq, tau, 3.0)
            for tau in (-delta, 0.0, delta)
        )
        assert x == pytest.approx(now, abs=1e-12)
        assert rate == pytest.approx((after - before) / (2 * delta), rel=1e-5, abs=1e-6)
        assert acceleration == pytest.approx((after - 2 * now + before) / delta**2, rel=1e-4, abs=1e-5)


def test_from_rest_the_target_is_the_linear_compromise_to_first_order():
    """Small motions from rest: q2 = -q1, q3 = -c q1, so x* = (w1 qN1 - w2 qN2 - w3 c qN3)/(w1 + w2 + w3 c²)."""
    weights, c = (1.0, 2.0, 3.0), 0.4
    nominal = ((1e-4, 0.0, 0.0), (-2e-4, 0.0, 0.0), (3e-5, 0.0, 0.0))
    x = CompromiseTarget(weights, c).solve(nominal, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0]
    linear = (1.0 * 1e-4 + 2.0 * 2e-4 - 3.0 * c * 3e-5) / (1.0 + 2.0 + 3.0 * c * c)
    assert x == pytest.approx(linear, rel=1e-6)


def _constant_inputs():
    return (0.01, -0.01, 0.0), (0.02, -0.02, 0.0), (0.5, -0.5, 0.1)


def test_adaptivity_waits_for_tau_na_after_the_start_and_for_the_paired_input():
    start, h = 0.37, 0.001
    q, dq, ddq = _constant_inputs()
    for delay in (0, 3):
        law = CompromiseLaw(CompromiseParameters(tau_na=0.004, response_delay=delay), start_time=start)
        out = CompromiseResult()
        flags = [law.cycle(start + k * h, q, dq, ddq, out).adaptivity_on for k in range(10)]
        assert out.active_axis == 1
        assert flags == [False] * max(4, delay + 1) + [True] * (10 - max(4, delay + 1))
    law = CompromiseLaw(CompromiseParameters(adaptive=False))
    assert not any(law.cycle(k * h, q, dq, ddq, out).adaptivity_on for k in range(10))
    assert out.ddq_deformed == out.ddq_des


def test_snapshot_and_restore_continue_the_same_cycles():
    q, dq, ddq = _constant_inputs()
    params = CompromiseParameters(response_delay=2)
    first = CompromiseLaw(params)
    out = CompromiseResult()
    for k in range(7):
        first.cycle(k * 0.001, q, dq, ddq, out)
    saved = first.snapshot()
    expected = [first.cycle(k * 0.001, q, dq, (ddq[0] + k, 0.0, 0.0), out).Q1 for k in range(7, 12)]
    second = CompromiseLaw(params)
    second.restore(saved)
    assert [second.cycle(k * 0.001, q, dq, (ddq[0] + k, 0.0, 0.0), out).Q1 for k in range(7, 12)] == expected


def test_tuned_weights_move_the_target():
    q, dq, ddq = _constant_inputs()
    law = CompromiseLaw(CompromiseParameters(adaptive=False))
    out = CompromiseResult()
    before = law.cycle(1.0, q, dq, ddq, out).q1_target
    law.params.w1 = 100.0
    law.apply_parameters()
    after = law.cycle(1.0, q, dq, ddq, out).q1_target
    nominal_q1 = out.qN[0]
    assert abs(after - nominal_q1) < 0.05 * abs(before - nominal_q1)


def test_a_non_finite_measurement_is_named():
    law = CompromiseLaw(CompromiseParameters())
    with pytest.raises(InputError, match="input dq3 = nan is not finite at t = 0.5"):
        law.cycle(0.5, (0.0, 0.0, 0.0), (0.0, 0.0, math.nan), (0.0, 0.0, 0.0), CompromiseResult())


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"w1": -1.0}, r"w1 = -1.0: must be >= 0"),
        ({"w1": 0.0, "w2": 0.0}, r"w1 \+ w2 must be > 0"),
        ({"w3": math.inf}, r"w3 = inf: must be finite"),
        ({"Lambda": 0.0}, r"Lambda = 0.0: must be > 0"),
        ({"tau_na": -0.001}, r"tau_na = -0.001: must be >= 0"),
        ({"response_delay": 1001}, r"response_delay = 1001: must be in 0..1000"),
        ({"Kc": 0.3639211765245108, "Dc": 0.19440193583908325, "Jc": 0.025206178329937177}, r"3 fixed points"),
    ],
)
def test_parameters_out_of_range_are_refused_by_name(changes, message):
    with pytest.raises(ParameterError, match=message):
        CompromiseLaw(CompromiseParameters(**changes))


def test_shared_parameters_have_the_time_sharing_controllers_defaults():
    from dataclasses import fields

    from controller import ControllerParameters

    ours, theirs = CompromiseParameters(), ControllerParameters()
    shared = [f.name for f in fields(CompromiseParameters) if not f.name.startswith("w")]
    assert {"Lambda", "Ac1", "tau_na", "adaptive", "M_a", "response_delay", "Q1_max", "qN3_omega"} <= set(shared)
    for name in shared:
        assert getattr(ours, name) == getattr(theirs, name), name


def _metrics(rms: dict[str, tuple[float, float, float]]) -> dict:
    return {"controllers": {key: {"axes": {f"q{i + 1}": {"rms_whole_run": value} for i, value in enumerate(values)}}
                            for key, values in rms.items()}}


def test_the_claim_holds_where_time_sharing_with_ssgfpt_beats_the_compromise_on_every_axis():
    keys = [variant.key for variant in VARIANTS]
    near = _metrics(dict(zip(keys, [(0.125, 0.091, 0.026), (0.026, 0.021, 0.0049), (0.12, 0.085, 0.025),
                                    (0.019, 0.017, 0.0035)])))
    claim = comparison_claim(near)
    assert claim["id"] == "time_sharing_vs_compromise" and claim["holds"] is True
    assert claim["measured"]["time_sharing_ssgfpt_below_compromise_ssgfpt"] == [False, False, False]
    assert "better on every axis, so the contrast holds" in claim["summary"]
    assert "0.019 rad" in claim["summary"] and set(claim) >= {"text", "criterion", "measured", "holds"}
    mixed = _metrics(dict(zip(keys, [(0.25, 0.21, 0.079), (0.2, 0.235, 0.09), (0.212, 0.174, 0.075),
                                     (0.183, 0.179, 0.082)])))
    claim = comparison_claim(mixed)
    assert claim["holds"] is False
    assert "better on q1, worse on q2, q3, so the contrast does not hold" in claim["summary"]
