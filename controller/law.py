"""One control cycle of the SSGFPT adaptive controller with rotary time-sharing.

Standard library only: this module ships inside the controller FMU.
"""

from __future__ import annotations

import math
from collections import deque

from .inverse_models import ApproximateModel
from .parameters import ControllerParameters
from .schedule import RotarySchedule
from .ssgfpt import Ssgfpt
from .tracking import SinusoidalMotion, desired_acceleration

__all__ = ["ControlLaw", "CycleResult", "InputError", "check_finite", "contraction_estimate", "limit_torque"]


class InputError(ValueError):
    """A non-finite measurement reached the controller; the message names it."""


INPUT_NAMES = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3")


def contraction_estimate(r: float, r_p: float, r_2p: float, r_3p: float, floor: float) -> float:
    """The observed contraction of the SSGFPT iteration, from four deformed inputs of
    one chain of eq. (2): r = r_k, r_p = r_{k-p}, r_2p = r_{k-2p}, r_3p = r_{k-3p}.

        rho_k = ((r_k - r_{k-p}) - (r_{k-p} - r_{k-2p}))
              / ((r_{k-p} - r_{k-2p}) - (r_{k-2p} - r_{k-3p}))

    The ratio of successive second differences: a slowly moving solution r*(t) adds
    a nearly constant amount to every change, which the second difference removes,
    so near the solution rho_k -> dG/dr = 1 + F'(x*) Ac f'.  0.0 when the
    denominator is not above ``floor`` in magnitude (the changes are at the level of
    the plant's integration error).  Evaluated in exactly this order.
    """
    step = r - r_p
    step_p = r_p - r_2p
    step_2p = r_2p - r_3p
    numerator = step - step_p
    denominator = step_p - step_2p
    if abs(denominator) > floor:
        return numerator / denominator
    return 0.0


class CycleResult:
    """The outputs of cycle k, held over [t_k, t_k + h]."""

    __slots__ = ("Q1", "active_axis", "adaptivity_on", "qN", "ddq_des", "ddq_deformed", "contraction", "saturated")

    def __init__(self) -> None:
        self.Q1 = 0.0
        self.active_axis = 1
        self.adaptivity_on = False
        self.qN = (0.0, 0.0, 0.0)
        self.ddq_des = 0.0
        self.ddq_deformed = 0.0
        self.contraction = 0.0
        self.saturated = False


class ControlLaw:
    """Steps 1-5 of docs/design.md section 2 for one cycle at a time.

    The observed response (the plant's acceleration of the active axis at t_k) is
    paired with the deformed input that caused it, ``response_delay`` cycles before
    the previous one: r_{k-1-d}.  Until that input exists, and during the first
    ``tau_na`` of every slot, adaptivity is off and r_k = ddq_des.

    It also estimates the contraction of the iteration (:func:`contraction_estimate`):
    the deformed inputs of the last 3 (d + 1) cycles are kept for it.
    """

    def __init__(self, params: ControllerParameters) -> None:
        params.validate()
        self.params = params
        self.ssgfpt = Ssgfpt(params.Kc, params.Dc, params.Jc)
        self.schedule = RotarySchedule((params.slot1, params.slot2, params.slot3), params.tau_na)
        self.nominal = tuple(
            SinusoidalMotion(
                getattr(params, f"qN{i}_offset"),
                getattr(params, f"qN{i}_amp"),
                getattr(params, f"qN{i}_omega"),
                getattr(params, f"qN{i}_phase"),
            )
            for i in (1, 2, 3)
        )
        self.apply_parameters()
        # r_{k-3p} .. r_{k-1}, p = d + 1: eq. (2) uses r_{k-p}, the contraction all three.
        self._stride = params.response_delay + 1
        self._inputs_history: deque[float] = deque(maxlen=3 * self._stride)
        self._adaptive_streak = 0
        self._previous_axis = 0
        self._previous_time: float | None = None
        self._previous_dq = (0.0, 0.0, 0.0)
        self.saturation_count = 0

    def apply_parameters(self) -> None:
        """Take over the tunable parameters (gains, approximate model, Q1_max)."""
        p = self.params
        self.model = ApproximateModel(p.M_a, p.L_a, p.m_a, p.Theta_a, p.g_a)
        self.gains = (p.Ac1, p.Ac2, p.Ac3)

    @property
    def x_star(self) -> float:
        return self.ssgfpt.x_star

    def initial_outputs(self, t: float) -> CycleResult:
        """Outputs before the first cycle: no torque, the nominal motion at t."""
        result = CycleResult()
        result.active_axis = self.schedule.locate(t)[0]
        result.qN = tuple(motion.at(t)[0] for motion in self.nominal)
        return result

    def cycle(self, t: float, q: tuple, dq: tuple, ddq: tuple, out: CycleResult) -> CycleResult:
        """Run cycle k at t = t_k with the measurements at t_k; fill and return ``out``."""
        check_finite(t, q, dq, () if self.params.acc_from_velocity else ddq)
        p = self.params
        axis, time_in_slot = self.schedule.locate(t)
        j = axis - 1
        nominal = [motion.at(t) for motion in self.nominal]
        qN, dqN, ddqN = nominal[j]
        ddq_des = desired_acceleration(p.Lambda, qN, dqN, ddqN, q[j], dq[j])

        if p.acc_from_velocity:
            previous_time = self._previous_time
            response = None if previous_time is None else (dq[j] - self._previous_dq[j]) / (t - previous_time)
            self._previous_time = t
            self._previous_dq = (dq[0], dq[1], dq[2])
        else:
            response = ddq[j]

        history = self._inputs_history
        stride = self._stride
        adaptivity_on = (
            p.adaptive
            and response is not None
            and len(history) >= stride
            and self.schedule.adaptivity_allowed(time_in_slot)
        )
        if adaptivity_on:
            r = self.ssgfpt.deform(self.gains[j], response, ddq_des, history[-stride])
            # Capped at 2p + 1: the count only has to reach it.
            streak = min(self._adaptive_streak + 1, 2 * stride + 1) if axis == self._previous_axis else 1
        else:
            r = ddq_des
            streak = 0
        self._adaptive_streak = streak
        self._previous_axis = axis
        if streak >= 2 * stride + 1:
            contraction = contraction_estimate(
                r, history[-stride], history[-2 * stride], history[-3 * stride], p.contraction_floor
            )
        else:
            contraction = 0.0
        history.append(r)

        torque, saturated = limit_torque(self.model.torque(axis, q[0], dq[0], r), p.Q1_max, t, axis, q[0])
        self.saturation_count += saturated

        out.Q1 = torque
        out.active_axis = axis
        out.adaptivity_on = adaptivity_on
        out.qN = (nominal[0][0], nominal[1][0], nominal[2][0])
        out.ddq_des = ddq_des
        out.ddq_deformed = r
        out.contraction = contraction
        out.saturated = saturated
        return out

    def snapshot(self) -> dict:
        """The law's memory, JSON-serializable (for FMU state save and restore)."""
        return {
            "inputs_history": list(self._inputs_history),
            "previous_time": self._previous_time,
            "previous_dq": list(self._previous_dq),
            "saturation_count": self.saturation_count,
            "adaptive_streak": self._adaptive_streak,
            "previous_axis": self._previous_axis,
        }

    def restore(self, snapshot: dict) -> None:
        self._inputs_history.clear()
        self._inputs_history.extend(snapshot["inputs_history"])
        self._previous_time = snapshot["previous_time"]
        self._previous_dq = tuple(snapshot["previous_dq"])
        self.saturation_count = snapshot["saturation_count"]
        self._adaptive_streak = snapshot["adaptive_streak"]
        self._previous_axis = snapshot["previous_axis"]


def check_finite(t: float, q: tuple, dq: tuple, ddq: tuple) -> None:
    """Raise InputError naming the first non-finite measurement (``ddq`` is empty when
    the law does not use it)."""
    if math.isfinite(sum(q) + sum(dq) + sum(ddq)):
        return
    for name, value in zip(INPUT_NAMES, (*q, *dq, *ddq)):
        if not math.isfinite(value):
            raise InputError(f"input {name} = {value!r} is not finite at t = {t!r}")
    raise InputError(f"inputs overflow at t = {t!r}")


def limit_torque(torque: float, limit: float, t: float, axis: int, q1: float) -> tuple[float, bool]:
    """(torque limited to ±limit, whether it was limited); a NaN torque raises InputError."""
    if -limit <= torque <= limit:
        return torque, False
    if math.isnan(torque):
        raise InputError(f"torque is not a number at t = {t!r} (axis {axis}, q1 = {q1!r})")
    return math.copysign(limit, torque), True
