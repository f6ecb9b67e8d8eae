"""Rotary time-sharing: which axis is controlled at t, and whether adaptivity is on."""

from __future__ import annotations

import math

__all__ = ["RotarySchedule", "SLOT_TOLERANCE"]

#: Times within this many seconds of a slot boundary count as on the boundary, so a
#: boundary that falls on a communication point switches exactly there even though
#: k*h is not exact in binary floating point.
SLOT_TOLERANCE = 1e-9


class RotarySchedule:
    """Slots (slot1, slot2, slot3) for axes 1, 2, 3, repeated forever from t = 0.

    During the first ``tau_na`` seconds of every slot adaptivity is off, to clear the
    controller's memory of the previously controlled axis.
    """

    __slots__ = ("slots", "tau_na", "period", "_starts")

    def __init__(self, slots: tuple[float, float, float], tau_na: float) -> None:
        if len(slots) != 3 or not all(math.isfinite(s) and s > 0.0 for s in slots):
            raise ValueError(f"slot lengths must be finite and > 0 (got {slots})")
        if not (math.isfinite(tau_na) and tau_na >= 0.0):
            raise ValueError(f"tau_na must be finite and >= 0 (got {tau_na})")
        self.slots = tuple(float(s) for s in slots)
        self.tau_na = float(tau_na)
        # Added in this order, not with sum(): from Python 3.12 on, sum() of floats is
        # compensated and can differ in the last bit (the native controller adds so too).
        self.period = self.slots[0] + self.slots[1] + self.slots[2]
        self._starts = (0.0, self.slots[0], self.slots[0] + self.slots[1])

    def locate(self, t: float) -> tuple[int, float]:
        """(axis 1..3, time since the start of its slot) at time t."""
        period = self.period
        turns = math.floor((t + SLOT_TOLERANCE) / period)
        phase = t - turns * period
        starts = self._starts
        if phase < starts[1] - SLOT_TOLERANCE:
            axis = 1
        elif phase < starts[2] - SLOT_TOLERANCE:
            axis = 2
        else:
            axis = 3
        return axis, max(0.0, phase - starts[axis - 1])

    def adaptivity_allowed(self, time_in_slot: float) -> bool:
        """True once the window of inactive adaptivity at the slot start has passed."""
        return time_in_slot >= self.tau_na - SLOT_TOLERANCE
