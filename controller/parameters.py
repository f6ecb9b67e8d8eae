"""The controller's parameters: names, defaults, units and allowed ranges.

The field names are the FMU's variable names, so the slave registers them by
iterating over this dataclass and nothing is listed twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from .ssgfpt import Ssgfpt

__all__ = ["CompromiseParameters", "ControllerParameters", "ParameterError", "TUNABLE"]

#: Parameters that may change during a run (FMI variability "tunable").
TUNABLE = "tunable"
FIXED = "fixed"


class ParameterError(ValueError):
    """A parameter value outside its allowed range; the message names the variable."""


def _param(default, description: str, unit: str = "", variability: str = FIXED):
    return field(default=default, metadata={"description": description, "unit": unit, "variability": variability})


def non_finite_problems(params) -> list[str]:
    """'name = value: must be finite' for every Real field that is not."""
    return [
        f"{f.name} = {getattr(params, f.name)!r}: must be finite"
        for f in fields(params)
        if f.type == "float" and not math.isfinite(getattr(params, f.name))
    ]


class Validated:
    """validate() for a parameter dataclass with a problems() method."""

    def validate(self) -> None:
        """Raise ParameterError naming the first bad value (all of them in the message)."""
        found = self.problems()
        if found:
            raise ParameterError("; ".join(found))


def ssgfpt_problems(Kc: float, Dc: float, Jc: float) -> list[str]:
    """SSGFPT needs one fixed point x*, where F is not numerically flat."""
    map_ = Ssgfpt(Kc, Dc, Jc)
    names = f"Kc, Dc, Jc = {Kc!r}, {Dc!r}, {Jc!r}"
    count = len(map_.fixed_points())
    if count != 1:
        return [f"{names}: the SSGFPT map has {count} fixed points; it needs exactly one (x*)"]
    slope = map_.F_prime(map_.x_star)
    if not slope > 1e-9:
        return [f"{names}: the SSGFPT map is saturated at x* (F'(x*) = {slope:.1e}); adaptivity would do nothing"]
    return []


@dataclass
class ControllerParameters(Validated):
    """Defaults: the paper's Table 2 and the default scenario of docs/design.md section 5."""

    Lambda: float = _param(4.0, "time constant of tracking, eq. (8)", "1/s", TUNABLE)
    Kc: float = _param(0.5, "SSGFPT parameter K_c")
    Dc: float = _param(0.6, "SSGFPT parameter D_c")
    Jc: float = _param(0.2, "SSGFPT parameter J_c")
    Ac1: float = _param(-0.75, "adaptive gain A_c for q1", "s2/rad", TUNABLE)
    Ac2: float = _param(-2.0, "adaptive gain A_c for q2", "s2/rad", TUNABLE)
    Ac3: float = _param(-2.0, "adaptive gain A_c for q3", "s2/m", TUNABLE)
    slot1: float = _param(2.0, "length of the q1 time slot", "s")
    slot2: float = _param(2.0, "length of the q2 time slot", "s")
    slot3: float = _param(1.0, "length of the q3 time slot", "s")
    tau_na: float = _param(0.005, "window of inactive adaptivity at the start of every slot", "s")
    adaptive: bool = _param(True, "SSGFPT adaptivity on (false: r = ddq_des, approximate model only)", "", TUNABLE)
    M_a: float = _param(7.5, "approximate cart mass", "kg", TUNABLE)
    L_a: float = _param(1.5, "approximate beam length", "m", TUNABLE)
    m_a: float = _param(3.0, "approximate dial mass", "kg", TUNABLE)
    Theta_a: float = _param(9.0, "approximate dial inertia (does not enter eqs. (5)-(7))", "kg.m2", TUNABLE)
    g_a: float = _param(14.715, "approximate gravitational acceleration", "m/s2", TUNABLE)
    response_delay: int = _param(
        0, "steps between a deformed input and the response that pairs with it (Jacobi master: 1)"
    )
    acc_from_velocity: bool = _param(
        False, "observe the response as the backward difference of the velocity; ddq inputs ignored"
    )
    Q1_max: float = _param(1000.0, "saturation of |Q1|", "N.m", TUNABLE)
    contraction_floor: float = _param(
        1e-9, "second differences of r up to this size give no contraction estimate (output 0)"
    )
    qN1_offset: float = _param(0.0, "nominal q1: offset", "rad")
    qN1_amp: float = _param(0.4, "nominal q1: amplitude", "rad")
    qN1_omega: float = _param(0.8, "nominal q1: angular frequency", "rad/s")
    qN1_phase: float = _param(0.0, "nominal q1: phase", "rad")
    qN2_offset: float = _param(0.0, "nominal q2: offset", "rad")
    qN2_amp: float = _param(-0.3, "nominal q2: amplitude", "rad")
    qN2_omega: float = _param(1.2, "nominal q2: angular frequency", "rad/s")
    qN2_phase: float = _param(0.0, "nominal q2: phase", "rad")
    qN3_offset: float = _param(0.0, "nominal q3: offset", "m")
    qN3_amp: float = _param(0.1, "nominal q3: amplitude", "m")
    qN3_omega: float = _param(0.6, "nominal q3: angular frequency", "rad/s")
    qN3_phase: float = _param(0.0, "nominal q3: phase", "rad")

    def problems(self) -> list[str]:
        """Every out-of-range value, each as 'name = value: allowed range'."""
        found: list[str] = []

        def check(name: str, ok: bool, allowed: str) -> None:
            if not ok:
                found.append(f"{name} = {getattr(self, name)!r}: must be {allowed}")

        found.extend(non_finite_problems(self))
        if found:
            return found
        for name in ("Lambda", "Kc", "Dc", "Jc", "slot1", "slot2", "slot3", "M_a", "L_a", "m_a", "Theta_a", "Q1_max"):
            check(name, getattr(self, name) > 0.0, "> 0")
        check("tau_na", self.tau_na >= 0.0, ">= 0")
        check("contraction_floor", self.contraction_floor >= 0.0, ">= 0")
        for name in ("slot1", "slot2", "slot3"):
            check(name, getattr(self, name) >= self.tau_na, f">= tau_na = {self.tau_na!r}")
        check("response_delay", 0 <= self.response_delay <= 1000, "in 0..1000")
        if self.Kc > 0.0 and self.Dc > 0.0 and self.Jc > 0.0:
            found.extend(ssgfpt_problems(self.Kc, self.Dc, self.Jc))
        return found


def _shared(name: str, description: str | None = None):
    """A field of ControllerParameters (default, unit, variability), optionally re-described."""
    source = ControllerParameters.__dataclass_fields__[name]
    metadata = dict(source.metadata)
    if description is not None:
        metadata["description"] = description
    return field(default=source.default, metadata=metadata)


@dataclass
class CompromiseParameters(Validated):
    """The compromise controller's parameters: the weights of its cost, and what it
    shares with the time-sharing controller (same names, defaults and units)."""

    w1: float = _param(1.0, "weight of the squared q1 error in the compromise cost", "1/rad2", TUNABLE)
    w2: float = _param(1.0, "weight of the squared q2 error in the compromise cost", "1/rad2", TUNABLE)
    w3: float = _param(1.0, "weight of the squared q3 error in the compromise cost", "1/m2", TUNABLE)
    Lambda: float = _shared("Lambda")
    Kc: float = _shared("Kc")
    Dc: float = _shared("Dc")
    Jc: float = _shared("Jc")
    Ac1: float = _shared("Ac1", "adaptive gain A_c for the q1 target's acceleration")
    tau_na: float = _shared("tau_na", "window of inactive adaptivity after the start")
    adaptive: bool = _shared("adaptive")
    M_a: float = _shared("M_a")
    L_a: float = _shared("L_a")
    m_a: float = _shared("m_a")
    Theta_a: float = _shared("Theta_a", "approximate dial inertia (cancels out of the target and eq. (5))")
    g_a: float = _shared("g_a")
    response_delay: int = _shared("response_delay")
    Q1_max: float = _shared("Q1_max")
    qN1_offset: float = _shared("qN1_offset")
    qN1_amp: float = _shared("qN1_amp")
    qN1_omega: float = _shared("qN1_omega")
    qN1_phase: float = _shared("qN1_phase")
    qN2_offset: float = _shared("qN2_offset")
    qN2_amp: float = _shared("qN2_amp")
    qN2_omega: float = _shared("qN2_omega")
    qN2_phase: float = _shared("qN2_phase")
    qN3_offset: float = _shared("qN3_offset")
    qN3_amp: float = _shared("qN3_amp")
    qN3_omega: float = _shared("qN3_omega")
    qN3_phase: float = _shared("qN3_phase")

    def problems(self) -> list[str]:
        """Every out-of-range value, each as 'name = value: allowed range'."""
        found = non_finite_problems(self)
        if found:
            return found

        def check(name: str, ok: bool, allowed: str) -> None:
            if not ok:
                found.append(f"{name} = {getattr(self, name)!r}: must be {allowed}")

        for name in ("w1", "w2", "w3", "tau_na"):
            check(name, getattr(self, name) >= 0.0, ">= 0")
        if self.w1 >= 0.0 and self.w2 >= 0.0 and not self.w1 + self.w2 > 0.0:
            found.append(
                f"w1, w2 = {self.w1!r}, {self.w2!r}: w1 + w2 must be > 0 (q3 depends on q1 through sin q1 only, "
                "so w3 alone does not fix the target)"
            )
        for name in ("Lambda", "Kc", "Dc", "Jc", "M_a", "L_a", "m_a", "Theta_a", "Q1_max"):
            check(name, getattr(self, name) > 0.0, "> 0")
        check("response_delay", 0 <= self.response_delay <= 1000, "in 0..1000")
        if self.Kc > 0.0 and self.Dc > 0.0 and self.Jc > 0.0:
            found.extend(ssgfpt_problems(self.Kc, self.Dc, self.Jc))
        return found
