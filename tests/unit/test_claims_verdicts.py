"""Each claim's verdict on made-up metrics, on both sides of and at its threshold
(the unit tier; tests/reproduction/test_reproduction_claims.py recomputes them from real runs)."""

from __future__ import annotations

import math

import pytest

from orchestrator.tora.claims import CLAIM_IDS, TEN, claims

AXES = ("q1", "q2", "q3")


def modes(slot_end=(1.0, 0.01), rms=(1.0, 0.5), torque_peak=(10.0, 20.0), torque_rms=(3.0, 4.0),
          acceleration=(1.0, 0.01), axis_overrides=None):
    """Per-mode metrics of one scenario: (non-adaptive, adaptive) values, the same on
    every axis unless ``axis_overrides`` = {(axis, key): (non-adaptive, adaptive)}."""
    keys = {"max_slot_end_error": slot_end, "rms_whole_run": rms, "acceleration_median_abs": acceleration}
    overrides = axis_overrides or {}
    made = {}
    for index, mode in enumerate(("non_adaptive", "adaptive")):
        axes = {axis: {key: overrides.get((axis, key), pair)[index] for key, pair in keys.items()} for axis in AXES}
        made[mode] = {"axes": axes, "torque": {"peak_abs": torque_peak[index], "rms": torque_rms[index]}}
    return made


def verdicts(metrics) -> dict[str, bool]:
    found = claims(metrics)
    assert [claim["id"] for claim in found] == list(CLAIM_IDS)
    assert all(isinstance(claim["holds"], bool) for claim in found)
    return {claim["id"]: claim["holds"] for claim in found}


def test_clear_cases_hold_and_their_opposites_do_not():
    assert verdicts(modes()) == dict.fromkeys(CLAIM_IDS, True)
    opposite = modes(slot_end=(0.01, 1.0), rms=(0.5, 1.0), torque_peak=(1.0, 100.0), torque_rms=(1.0, 0.01),
                     acceleration=(0.01, 1.0))
    assert verdicts(opposite) == dict.fromkeys(CLAIM_IDS, False)


@pytest.mark.parametrize("claim, key", [("own_slot_tracking", "max_slot_end_error"),
                                        ("acceleration_realized", "acceleration_median_abs")])
def test_a_tenfold_improvement_holds_exactly_at_ten(claim, key):
    argument = {"own_slot_tracking": "slot_end", "acceleration_realized": "acceleration"}[claim]
    assert verdicts(modes(**{argument: (1.0, 0.1)}))[claim] is True  # 1.0 / 0.1 == 10.0 exactly
    assert 1.0 / 0.1 == TEN
    assert verdicts(modes(**{argument: (1.0, math.nextafter(0.1, 1.0))}))[claim] is False
    assert verdicts(modes(**{argument: (1.0, 0.0)}))[claim] is True  # perfect: an infinite ratio
    assert verdicts(modes(**{argument: (1.0, 1.0)}))[claim] is False
    for axis in AXES:  # every axis must hold: one failing axis fails the claim
        only = modes(**{argument: (1.0, 0.01)}, axis_overrides={(axis, key): (1.0, 0.2)})
        assert verdicts(only)[claim] is False, axis


def test_vicinity_needs_a_strictly_smaller_rms_on_every_axis():
    assert verdicts(modes(rms=(1.0, math.nextafter(1.0, 0.0))))["vicinity"] is True
    assert verdicts(modes(rms=(1.0, 1.0)))["vicinity"] is False
    assert verdicts(modes(rms=(1.0, 2.0)))["vicinity"] is False
    for axis in AXES:
        assert verdicts(modes(axis_overrides={(axis, "rms_whole_run"): (1.0, 1.5)}))["vicinity"] is False, axis


@pytest.mark.parametrize(
    "peak, rms, holds",
    [
        ((10.0, 100.0), (1.0, 1.0), True),  # ratio 10: the edge, inside
        ((10.0, 1.0), (1.0, 1.0), True),  # ratio 1/10, inside
        ((10.0, math.nextafter(100.0, 200.0)), (1.0, 1.0), False),
        ((10.0, math.nextafter(1.0, 0.0)), (1.0, 1.0), False),
        ((1.0, 1.0), (2.0, 20.0), True),
        ((1.0, 1.0), (2.0, 21.0), False),  # the RMS alone out of range
        ((1.0, 1.0), (20.0, 1.9), False),
        ((1.0, 2.0), (1.0, 3.0), True),
    ],
)
def test_torques_of_the_same_order_within_a_factor_ten_either_way(peak, rms, holds):
    found = {claim["id"]: claim for claim in claims(modes(torque_peak=peak, torque_rms=rms))}
    assert found["torque_same_order"]["holds"] is holds
    measured = found["torque_same_order"]["measured"]
    assert measured["peak_ratio_adaptive_over_non_adaptive"] == peak[1] / peak[0]
    assert measured["rms_ratio_adaptive_over_non_adaptive"] == rms[1] / rms[0]


def test_the_measured_figures_are_the_inputs_and_their_ratios():
    found = {claim["id"]: claim for claim in claims(modes(slot_end=(2.0, 0.05)))}
    q3 = found["own_slot_tracking"]["measured"]["q3"]
    assert (q3["non_adaptive"], q3["adaptive"], q3["unit"], q3["ratio"]) == (2.0, 0.05, "m", 2.0 / 0.05)
    assert found["own_slot_tracking"]["summary"] == "q1 40x, q2 40x, q3 40x"
    assert all(found[claim_id]["text"] for claim_id in CLAIM_IDS)
