"""Rotary time-sharing: slot boundaries on communication points, the tau_na window."""

import math
from fractions import Fraction

import pytest

from controller import RotarySchedule


@pytest.fixture
def paper():
    return RotarySchedule((2.0, 2.0, 1.0), 0.005)


@pytest.mark.parametrize(
    "k, axis",
    [(0, 1), (1999, 1), (2000, 2), (3999, 2), (4000, 3), (4999, 3), (5000, 1), (7000, 2), (29999, 3)],
)
def test_boundaries_on_communication_points_switch_exactly_there(paper, k, axis):
    assert paper.locate(k * 0.001)[0] == axis


def test_boundaries_survive_binary_rounding():
    """0.1-s slots at a 0.1-s step: k*h is off by an ulp, the switch is not."""
    schedule = RotarySchedule((0.3, 0.3, 0.3), 0.0)
    axes = [schedule.locate(k * 0.1)[0] for k in range(18)]
    assert axes == [1, 1, 1, 2, 2, 2, 3, 3, 3] * 2


def test_adaptivity_is_off_for_the_first_tau_na_of_every_slot(paper):
    for slot_start in (0, 2000, 4000, 5000, 12000):
        flags = [paper.adaptivity_allowed(paper.locate((slot_start + i) * 0.001)[1]) for i in range(8)]
        assert flags == [False] * 5 + [True] * 3


def test_time_in_slot(paper):
    axis, since = paper.locate(6.5)
    assert (axis, since) == (1, pytest.approx(1.5))


@pytest.mark.parametrize("slots, tau", [((0.0, 1.0, 1.0), 0.0), ((1.0, -1.0, 1.0), 0.0), ((1.0, 1.0, 1.0), -0.1)])
def test_rejects_bad_slots(slots, tau):
    with pytest.raises(ValueError):
        RotarySchedule(slots, tau)


def _exact_axis(k: int, h: str, slots: tuple[str, str, str]) -> tuple[int, Fraction]:
    """(axis, time in slot) at t = k h in exact decimal arithmetic: the answer for a
    communication point that the binary k * h only approximates."""
    lengths = [Fraction(s) for s in slots]
    phase = (k * Fraction(h)) % sum(lengths)
    axis = 1 if phase < lengths[0] else 2 if phase < lengths[0] + lengths[1] else 3
    return axis, phase - sum(lengths[: axis - 1])


@pytest.mark.parametrize(
    "h, slots",
    [
        ("0.1", ("0.3", "0.3", "0.3")),
        ("0.1", ("0.7", "0.5", "0.3")),
        ("0.001", ("2.0", "2.0", "1.0")),
        ("0.003", ("0.7", "1.1", "0.9")),
        ("0.007", ("0.301", "0.49", "0.119")),
        ("0.05", ("0.35", "0.15", "0.6")),
        ("0.3", ("0.9", "0.6", "1.2")),
    ],
)
def test_every_communication_point_is_in_the_slot_exact_arithmetic_gives(h, slots):
    """The points around every slot boundary and every period boundary (the wrap) of
    60 periods."""
    schedule = RotarySchedule(tuple(float(s) for s in slots), 0.0)
    lengths = [Fraction(s) for s in slots]
    period, step = sum(lengths), Fraction(h)
    near = set()
    for turn in range(60):
        for offset in (0, lengths[0], lengths[0] + lengths[1]):
            boundary = (turn * period + offset) / step  # in steps
            near.update(range(math.floor(boundary) - 2, math.ceil(boundary) + 3))
    wraps = 0
    for k in sorted(k for k in near if k >= 0):
        axis, since = schedule.locate(k * float(h))
        expected_axis, expected_since = _exact_axis(k, h, slots)
        assert axis == expected_axis, (k, k * float(h))
        assert since == pytest.approx(float(expected_since), abs=1e-9), (k, k * float(h))
        assert since >= 0.0
        wraps += expected_axis == 1 and expected_since == 0
    assert wraps >= 20  # the grid does hit the period boundaries


def test_the_first_cycle_of_a_period_is_axis_1_with_nothing_elapsed():
    """Whatever the binary rounding of k h and of the period, the wrap lands on axis 1
    with the adaptivity window starting again."""
    schedule = RotarySchedule((0.7, 0.5, 0.3), 0.05)
    period = 0.7 + 0.5 + 0.3
    below = [turn * period for turn in range(1, 200)]
    for t in below:
        for nudge in (-2e-10, 0.0, 2e-10):  # within the tolerance of the boundary
            axis, since = schedule.locate(t + nudge)
            assert axis == 1 and since <= 3e-10, (t, nudge, axis, since)
            assert not schedule.adaptivity_allowed(since)
        axis, _ = schedule.locate(t - 1e-6)  # clearly before: still the last slot
        assert axis == 3
