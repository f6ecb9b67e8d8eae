"""results/summary.md: the claims of every scenario first, then per-axis metrics with
units, and plainly where a claim does not hold and why."""

from __future__ import annotations

from typing import Mapping

from .claims import TEN
from .constants import ACCELERATION_UNITS, UNITS

__all__ = ["summary_markdown"]

#: Why a claim can fail, per claim (what the measured figures then mean).
REASONS = {
    "own_slot_tracking": (
        "an axis's error at the end of its slot is what is left of the error it entered the slot with after one "
        "slot of tracking; a short slot, or a large entry error left by the other axes' slots, leaves more"
    ),
    "vicinity": (
        "from rest the plant keeps q2 = -q1 and q3 = -mL sin q1/(m+M) whatever the torque (docs/design.md, "
        "conservation laws), so off its slot each axis follows what the other axes demand; the nominal motions "
        "miss these laws by {dial:.3g} rad (dial) and {cart:.3g} m (cart) at most"
    ),
    "torque_same_order": "adaptivity changes the torque by more than an order of magnitude",
    "acceleration_realized": (
        "the SSGFPT iteration did not bring the realized acceleration to the desired one within the adaptive "
        "cycles (see the contraction estimate per axis)"
    ),
    "time_sharing_vs_compromise": (
        "with unrelated nominal motions the compromise spreads the error over all axes at all times, while "
        "time-sharing leaves each axis to drift outside its own slot; adaptation, not time-sharing, is what "
        "beats the compromise where the motions nearly agree (see the comparison table)"
    ),
}


def _fmt(value: float, unit: str = "") -> str:
    text = f"{value:.3g}" if isinstance(value, (int, float)) else str(value)
    return f"{text} {unit}".strip()


def _claims_table(results: Mapping[str, dict]) -> list[str]:
    """Every claim id of any scenario, in first-seen order (a part may add claims)."""
    names = list(results)
    lines = ["| claim | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    ids = list(dict.fromkeys(claim["id"] for name in names for claim in results[name]["claims"]))
    for claim_id in ids:
        cells = []
        for name in names:
            claim = next((c for c in results[name]["claims"] if c["id"] == claim_id), None)
            if claim is None:
                cells.append("not measured")
                continue
            cells.append(f"{'**holds**' if claim['holds'] else '**does not hold**'}: {claim['summary']}")
        lines.append(f"| `{claim_id}` | " + " | ".join(cells) + " |")
    return lines


def _axis_table(metrics: dict) -> list[str]:
    lines = [
        "| mode | axis | RMS whole run | RMS own slots | slot-end error max | slot-end error median "
        "| max abs error | accel. RMS | accel. median | contraction median | alternating share |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for mode, data in metrics["modes"].items():
        for axis_name, m in data["axes"].items():
            axis = int(axis_name[1:])
            unit, acc = UNITS[axis], ACCELERATION_UNITS[axis]
            lines.append(
                f"| {mode.replace('_', '-')} | {axis_name} | {_fmt(m['rms_whole_run'], unit)} "
                f"| {_fmt(m['rms_own_slots'], unit)} | {_fmt(m['max_slot_end_error'], unit)} "
                f"| {_fmt(m['median_slot_end_error'], unit)} | {_fmt(m['max_abs_error'], unit)} "
                f"| {_fmt(m['acceleration_rms'], acc)} | {_fmt(m['acceleration_median_abs'], acc)} "
                f"| {_fmt(m['contraction_median'])} | {_fmt(m['alternating_share'])} |"
            )
    return lines


def _torque_table(metrics: dict) -> list[str]:
    lines = ["| mode | peak abs Q1 | RMS Q1 | wall time |", "|---|---|---|---|"]
    for mode, data in metrics["modes"].items():
        wall = data["wall_time_s"]
        lines.append(f"| {mode.replace('_', '-')} | {_fmt(data['torque']['peak_abs'], 'N m')} "
                     f"| {_fmt(data['torque']['rms'], 'N m')} | {_fmt(wall, 's') if wall is not None else '-'} |")
    return lines


def _failures(name: str, metrics: dict) -> list[str]:
    lines = []
    contradiction = metrics.get("contradiction", {})
    for claim in metrics["claims"]:
        if claim["holds"]:
            continue
        reason = claim.get("why") or REASONS.get(claim["id"], "see the measured figures")
        reason = reason.format(
            dial=contradiction.get("dial_max_abs_qN1_plus_qN2_rad", float("nan")),
            cart=contradiction.get("cart_max_abs_qN3_plus_mL_sin_qN1_over_m_plus_M_m", float("nan")),
        )
        lines.append(f"* `{claim['id']}` does not hold in `{name}` ({claim['summary']}; criterion: "
                     f"{claim['criterion']}). Why: {reason}.")
    return lines


def summary_markdown(results: Mapping[str, dict], sections: Mapping[str, list[str]] | None = None) -> str:
    """The whole summary of a reproduction (scenario name -> its metrics); ``sections``
    (scenario name -> Markdown lines) follow that scenario's tables."""
    lines = [
        "# SSGFPT reproduction: the paper's claims, measured",
        "",
        f"Each claim quotes the paper; its criterion is an order-of-magnitude test (factor {TEN:g}) or a plain "
        "comparison of the two modes, measured on the runs' CSV files (metrics.json of each scenario has the "
        "full figures and the provenance).",
        "",
        *_claims_table(results),
        "",
    ]
    failures = [line for name, metrics in results.items() for line in _failures(name, metrics)]
    lines += ["## Where a claim does not hold", ""] + (failures or ["Every claim holds in every scenario."]) + [""]
    for name, metrics in results.items():
        scenario = metrics["scenario"]
        lines += [
            f"## Scenario `{name}`",
            "",
            f"Shows: {scenario['shows']}. Cannot show: {scenario['cannot_show']}.",
            "",
            "Errors e_i = qN_i - q_i per control cycle. 'Own slots': the cycles in which the axis is controlled; "
            "'slot end': the last cycle of each of its slots. Acceleration: realized minus desired over the "
            "adaptive run's adaptive cycles of the axis (the same cycles for the non-adaptive run). Contraction: "
            "the controller's estimate of dG/dr where it gives one (median), and the share of those cycles where "
            "it is negative (the iteration alternates).",
            "",
            *_axis_table(metrics),
            "",
            *_torque_table(metrics),
            "",
            *(sections or {}).get(name, []),
        ]
    return "\n".join(lines)
