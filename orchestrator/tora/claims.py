"""The paper's claims about its section 4, each with a criterion measured on the runs.

Every claim quotes the paper's sentence, states how it is measured, gives the measured
figures and whether it holds.  The thresholds are order-of-magnitude statements, as
the paper's own wording is ("precisely", "same order of magnitude"): a factor of
TEN either way.
"""

from __future__ import annotations

from typing import Mapping

from .constants import AXES, UNITS

__all__ = ["CLAIM_IDS", "TEN", "claims"]

#: "An order of magnitude": the factor every criterion below uses.
TEN = 10.0

QUOTES = {
    "own_slot_tracking": (
        "It is evident that within its own time-slot each of the adaptively controlled axle was adjusted to "
        "track the nominal motion that was prescribed to it."
    ),
    "vicinity": (
        "However, due to the rotation of the adaptive slots the motion of each axle was kept in the vicinity "
        "of the nominal trajectory."
    ),
    "torque_same_order": (
        "The adaptive and the non-adaptive cases worked with control torques within the same order of magnitude."
    ),
    "acceleration_realized": (
        "Evidently, in the appropriate adaptive sessions, the suggested fixed point transformation precisely "
        "realized the kinematically prescribed trajectory tracking, for the actually controlled coordinate."
    ),
}
CLAIM_IDS = tuple(QUOTES)


def _axes(modes: Mapping[str, dict], key: str) -> dict[str, tuple[float, float]]:
    """(non-adaptive, adaptive) value of one per-axis metric, per axis."""
    return {
        f"q{axis}": (modes["non_adaptive"]["axes"][f"q{axis}"][key], modes["adaptive"]["axes"][f"q{axis}"][key])
        for axis in AXES
    }


def _ratio(non_adaptive: float, adaptive: float) -> float:
    return non_adaptive / adaptive if adaptive > 0 else float("inf")


def claims(modes: Mapping[str, dict]) -> list[dict]:
    """The four claims, measured on the per-mode metrics of one scenario."""
    units = {f"q{axis}": unit for axis, unit in UNITS.items()}
    found = []

    slot_end = _axes(modes, "max_slot_end_error")
    ratios = {axis: _ratio(*values) for axis, values in slot_end.items()}
    found.append({
        "id": "own_slot_tracking",
        "criterion": f"on every axis the largest |qN_i - q_i| at the end of the axis's slots is at least {TEN:g}x "
                     "smaller with adaptivity than without",
        "measured": {axis: {"non_adaptive": na, "adaptive": ad, "unit": units[axis], "ratio": ratios[axis]}
                     for axis, (na, ad) in slot_end.items()},
        "summary": ", ".join(f"{axis} {ratios[axis]:.3g}x" for axis in ratios),
        "holds": all(ratio >= TEN for ratio in ratios.values()),
    })

    whole = _axes(modes, "rms_whole_run")
    found.append({
        "id": "vicinity",
        "criterion": "on every axis the RMS of qN_i - q_i over the whole run is smaller with adaptivity than without",
        "measured": {axis: {"non_adaptive": na, "adaptive": ad, "unit": units[axis], "ratio": _ratio(na, ad)}
                     for axis, (na, ad) in whole.items()},
        "summary": ", ".join(f"{axis} {ad:.3g} vs {na:.3g} {units[axis]}" for axis, (na, ad) in whole.items()),
        "holds": all(ad < na for na, ad in whole.values()),
    })

    torque = {mode: modes[mode]["torque"] for mode in ("non_adaptive", "adaptive")}
    peak_ratio = torque["adaptive"]["peak_abs"] / torque["non_adaptive"]["peak_abs"]
    rms_ratio = torque["adaptive"]["rms"] / torque["non_adaptive"]["rms"]
    found.append({
        "id": "torque_same_order",
        "criterion": f"peak |Q1| and RMS Q1 of the adaptive run are within a factor {TEN:g} of the non-adaptive run's",
        "measured": {"peak_abs_Q1": {mode: torque[mode]["peak_abs"] for mode in torque} | {"unit": "N m"},
                     "rms_Q1": {mode: torque[mode]["rms"] for mode in torque} | {"unit": "N m"},
                     "peak_ratio_adaptive_over_non_adaptive": peak_ratio,
                     "rms_ratio_adaptive_over_non_adaptive": rms_ratio},
        "summary": f"peak {torque['adaptive']['peak_abs']:.3g} vs {torque['non_adaptive']['peak_abs']:.3g} N m, "
                   f"RMS {torque['adaptive']['rms']:.3g} vs {torque['non_adaptive']['rms']:.3g} N m",
        "holds": all(1.0 / TEN <= ratio <= TEN for ratio in (peak_ratio, rms_ratio)),
    })

    median = _axes(modes, "acceleration_median_abs")
    acceleration_ratios = {axis: _ratio(*values) for axis, values in median.items()}
    found.append({
        "id": "acceleration_realized",
        "criterion": f"on every axis the median |realized - desired acceleration| over the adaptive run's adaptive "
                     f"cycles is at least {TEN:g}x smaller than the non-adaptive run's on the same cycles",
        "measured": {axis: {"non_adaptive": na, "adaptive": ad, "ratio": acceleration_ratios[axis]}
                     for axis, (na, ad) in median.items()},
        "summary": ", ".join(f"{axis} {acceleration_ratios[axis]:.3g}x" for axis in acceleration_ratios),
        "holds": all(ratio >= TEN for ratio in acceleration_ratios.values()),
    })
    for claim in found:
        claim["text"] = QUOTES[claim["id"]]
    return [{key: claim[key] for key in ("id", "text", "criterion", "measured", "summary", "holds")}
            for claim in found]
