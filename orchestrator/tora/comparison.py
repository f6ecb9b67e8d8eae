"""Time-sharing against the optimal compromise, each without and with SSGFPT, on one plant.

The paper's title contrasts its rotary time-sharing with "the framework of optimal
controllers", a cost over the three tracking errors whose minimum is a compromise.
:func:`compare` runs both kinds of controller FMU in the same closed loop (the
compromise controller swapped in for the controller instance, no connection changes),
each non-adaptive and with SSGFPT, and measures where the contrast holds
(docs/comparison.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from ..observers import StopOnSignal
from ..protocol import MasterError
from .api import default_system, simulate
from .constants import AXES, DEFAULT_BUILD_DIR, DEFAULT_STOP_TIME, MODE_PARAMETER, UNITS
from .metrics import CycleTable, cycle_table, rms, slot_ends
from .scenarios import OVERRIDES
from .style import limit_with_marks

__all__ = [
    "CLAIM_ID",
    "COMPROMISE_MODEL",
    "VARIANTS",
    "compare",
    "comparison_claim",
    "comparison_markdown",
    "comparison_metrics",
    "write_comparison_figures",
]

#: The compromise controller FMU, built beside the default system.
COMPROMISE_MODEL = "CompromiseController"
CLAIM_ID = "time_sharing_vs_compromise"
#: The scenarios of docs/design.md section 5 as parameter overrides on the FMU defaults.
QUOTE = (
    "In our approach the cost function is completely eliminated according to the idea of time-sharing. "
    "[...] In contrast to the traditional optimal control, that formally is made complicated, because of "
    "the use of cost functionals, the herein applied approach allows simple combination with a non "
    "Lyapunov function-based adaptive design."
)


@dataclass(frozen=True)
class Variant:
    """One of the four controllers: which FMU, with or without SSGFPT."""

    key: str
    label: str
    compromise: bool
    adaptive: bool
    colour: str


VARIANTS: tuple[Variant, ...] = (
    Variant("time_sharing_non_adaptive", "time-sharing, non-adaptive", False, False, "tab:gray"),
    Variant("time_sharing_ssgfpt", "time-sharing, SSGFPT", False, True, "tab:red"),
    Variant("compromise_non_adaptive", "compromise, non-adaptive", True, False, "tab:blue"),
    Variant("compromise_ssgfpt", "compromise, SSGFPT", True, True, "tab:green"),
)
_VARIANT = {variant.key: variant for variant in VARIANTS}


def compare(
    scenario: str,
    out_dir: Path,
    stop_time: float = DEFAULT_STOP_TIME,
    system_dir: Path = DEFAULT_BUILD_DIR,
    progress: bool = False,
    existing_runs: Mapping[str, Path] | None = None,
    parameters: Mapping[str, object] | None = None,
    system: Path | None = None,
) -> dict:
    """Run the four controllers on ``scenario``; write their CSVs, comparison.json,
    comparison.md and the overlaid figures into out_dir; return the metrics, with the
    ``time_sharing_vs_compromise`` claim under ``"claim"``.

    ``system_dir`` holds ToraClosedLoop.ssp and CompromiseController.fmu (both built
    there first if missing).  ``existing_runs`` maps a variant's key to the result CSV
    of a run already made with the same scenario and stop time (e.g. reproduce's
    ``non_adaptive.csv`` and ``adaptive.csv`` for the two time-sharing variants); those
    are read instead of run again.  ``parameters`` replace the scenario's overrides
    (e.g. reproduce's with --set on top); ``system`` replaces system_dir's
    ToraClosedLoop.ssp.
    """
    if scenario not in OVERRIDES:
        raise MasterError(f"scenario {scenario!r}: unknown (choose from {', '.join(OVERRIDES)})")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = dict(parameters) if parameters is not None else OVERRIDES[scenario]
    system = Path(system) if system is not None else default_system(Path(system_dir))
    compromise = compromise_fmu(Path(system_dir))
    existing_runs = dict(existing_runs or {})
    unknown = set(existing_runs) - set(_VARIANT)
    if unknown:
        raise MasterError(f"existing runs {sorted(unknown)}: no such controller (choose from {', '.join(_VARIANT)})")
    tables = {}
    for variant in VARIANTS:
        if variant.key in existing_runs:
            tables[variant.key] = cycle_table(pd.read_csv(existing_runs[variant.key]))
            continue
        output = out_dir / f"{variant.key}.csv"
        with StopOnSignal() as guard:  # a stop signal ends the run between two steps, never inside an FMU
            simulate(
                system,
                stop_time=stop_time,
                parameters={**settings, MODE_PARAMETER: variant.adaptive},
                replace={"controller": compromise} if variant.compromise else None,
                output=output,
                record=False,
                progress=progress,
                progress_label=f"{variant.label:>27} ",
                observers=[guard],
            )  # a signal after the last step: StopOnSignal raises as the block ends
        tables[variant.key] = cycle_table(pd.read_csv(output))
    result = comparison_metrics(tables)
    result["claim"] = comparison_claim(result)
    result["scenario"] = {"name": scenario, "stop_time": stop_time, "parameters": settings}
    result["figures"] = [str(path) for path in write_comparison_figures(tables, out_dir, scenario)]
    (out_dir / "comparison.json").write_text(json.dumps(result, indent=2) + "\n")
    (out_dir / "comparison.md").write_text(comparison_markdown(result))
    return result


def compromise_fmu(system_dir: Path) -> Path:
    """system_dir/CompromiseController.fmu, built there first if it is missing."""
    path = system_dir / f"{COMPROMISE_MODEL}.fmu"
    if not path.exists():
        from fmus.build import build_model

        build_model(COMPROMISE_MODEL, system_dir)
    return path


def comparison_metrics(tables: Mapping[str, CycleTable]) -> dict:
    """Per controller and axis: whole-run RMS and max |qN_i - q_i|, the max error at
    the ends of the axis's slots, and peak |Q1|.

    Slot ends are those of the time-sharing schedule (the time-sharing SSGFPT run's
    active axis); the compromise controllers have no slots and are measured at the
    same cycles, so all four rows compare on the same instants.
    """
    schedule = tables["time_sharing_ssgfpt"].active_axis
    ends = {axis: slot_ends(schedule == axis) for axis in AXES}
    controllers = {}
    for key, table in tables.items():
        axes = {}
        for axis in AXES:
            error = table.error(axis)
            axes[f"q{axis}"] = {
                "rms_whole_run": rms(error),
                "max_abs_error": float(np.max(np.abs(error))),
                "max_error_at_slot_ends": float(np.max(np.abs(error[ends[axis]]))) if ends[axis].size else float("nan"),
                "unit": UNITS[axis],
            }
        controllers[key] = {
            "label": _VARIANT[key].label,
            "axes": axes,
            "peak_abs_Q1": float(np.max(np.abs(table.Q1))),
            "rms_Q1": rms(table.Q1),
        }
    return {"controllers": controllers}


def _whole_run(metrics: dict, key: str) -> list[float]:
    return [metrics["controllers"][key]["axes"][f"q{axis}"]["rms_whole_run"] for axis in AXES]


def _triple(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{value:.3g} {UNITS[axis]}" for axis, value in zip(AXES, values)) + "]"


def _versus(ours: Sequence[float], theirs: Sequence[float]) -> str:
    """'better on every axis' / 'worse on every axis' / 'better on q1, worse on q2, q3'."""
    better = [f"q{axis}" for axis, a, b in zip(AXES, ours, theirs) if a < b]
    worse = [f"q{axis}" for axis, a, b in zip(AXES, ours, theirs) if not a < b]
    if not worse:
        return "better on every axis"
    if not better:
        return "worse on every axis"
    return f"better on {', '.join(better)}, worse on {', '.join(worse)}"


def comparison_claim(metrics: dict) -> dict:
    """The ``time_sharing_vs_compromise`` claim: {id, text, criterion, measured, summary, holds}.

    The paper's contrast is its adaptive time-sharing against the cost-function
    compromise computed from the (approximate) model, i.e. without adaptation; the
    compromise with SSGFPT on its target separates what time-sharing adds from what
    adaptation adds.
    """
    ts_na, ts_ad, co_na, co_ad = (_whole_run(metrics, variant.key) for variant in VARIANTS)
    holds = all(a < b for a, b in zip(ts_ad, co_na))
    summary = (
        f"whole-run RMS (q1, q2, q3): time-sharing with SSGFPT {_triple(ts_ad)} against the compromise "
        f"{_triple(co_na)}: {_versus(ts_ad, co_na)}, so the contrast {'holds' if holds else 'does not hold'}; "
        f"against the compromise with SSGFPT on its target {_triple(co_ad)}: {_versus(ts_ad, co_ad)}; "
        f"without adaptation, time-sharing {_triple(ts_na)}: {_versus(ts_na, co_na)} than the compromise"
    )
    return {
        "id": CLAIM_ID,
        "text": QUOTE,
        "criterion": (
            "on every axis the whole-run RMS of qN_i - q_i with time-sharing and SSGFPT is below that of the "
            "non-adaptive optimal-compromise controller (same plant, same approximate model, same PD gains); "
            "the compromise with SSGFPT and both controllers without adaptation are measured beside it"
        ),
        "measured": {
            "rms_whole_run": {variant.key: dict(zip((f"q{axis}" for axis in AXES), values))
                              for variant, values in zip(VARIANTS, (ts_na, ts_ad, co_na, co_ad))},
            "units": {f"q{axis}": UNITS[axis] for axis in AXES},
            "time_sharing_ssgfpt_below_compromise_non_adaptive": [a < b for a, b in zip(ts_ad, co_na)],
            "time_sharing_ssgfpt_below_compromise_ssgfpt": [a < b for a, b in zip(ts_ad, co_ad)],
        },
        "summary": summary,
        "holds": holds,
    }


def comparison_markdown(result: dict) -> str:
    """The table of the four controllers, and the claim with its numbers."""
    scenario = result.get("scenario", {}).get("name", "")
    lines = [
        f"# Time-sharing against the optimal compromise{f' ({scenario})' if scenario else ''}",
        "",
        "Errors e_i = qN_i - q_i over all control cycles. Slot ends: the last cycle of each of the axis's slots",
        "in the time-sharing schedule; the compromise controllers have no slots and are measured at the same",
        "cycles.",
        "",
        "| controller | axis | RMS whole run | max abs error | max error at slot ends | peak abs Q1 [N m] |",
        "|---|---|---|---|---|---|",
    ]
    for data in result["controllers"].values():
        for axis, m in data["axes"].items():
            unit = m["unit"]
            lines.append(
                f"| {data['label']} | {axis} | {m['rms_whole_run']:.3g} {unit} | {m['max_abs_error']:.3g} {unit} "
                f"| {m['max_error_at_slot_ends']:.3g} {unit} | {data['peak_abs_Q1']:.3g} |"
            )
    claim = result["claim"]
    lines += [
        "",
        f"`{claim['id']}` **{'holds' if claim['holds'] else 'does not hold'}**: {claim['summary']}.",
        "",
        f"Criterion: {claim['criterion']}.",
    ]
    return "\n".join(lines) + "\n"


def write_comparison_figures(tables: Mapping[str, CycleTable], out_dir: Path, scenario: str = "") -> list[Path]:
    """comparison_errors.png, comparison_positions.png, comparison_torque.png: the four
    controllers overlaid, one panel per axis (the torque in one panel)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    suffix = f" ({scenario})" if scenario else ""
    paths = []
    for name, title in (("errors", "Tracking errors"), ("positions", "Positions")):
        figure, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        figure.subplots_adjust(left=0.09, right=0.97, top=0.93, bottom=0.07, hspace=0.15)
        for ax, axis in zip(axes, AXES):
            if name == "positions":
                any_table = next(iter(tables.values()))
                ax.plot(any_table.time, any_table.qN[axis], color="black", lw=1.4, ls="--", label="nominal")
            for key, table in tables.items():
                values = table.error(axis) if name == "errors" else table.q[axis]
                ax.plot(table.time, values, color=_VARIANT[key].colour, lw=0.9, label=_VARIANT[key].label)
            symbol = f"$q_{axis}^N - q_{axis}$" if name == "errors" else f"$q_{axis}$"
            ax.set_ylabel(f"{symbol} [{UNITS[axis]}]")
            ax.grid(True, lw=0.3, alpha=0.6)
        axes[0].legend(loc="upper right", fontsize=8, framealpha=0.85, ncol=2)
        axes[-1].set_xlabel("time [s]")
        figure.suptitle(f"{title}: time-sharing against the optimal compromise{suffix}")
        paths.append(out_dir / f"comparison_{name}.png")
        figure.savefig(paths[-1], dpi=110)
        plt.close(figure)

    figure, ax = plt.subplots(figsize=(10, 4))
    figure.subplots_adjust(left=0.09, right=0.97, top=0.88, bottom=0.13)
    for key, table in tables.items():
        ax.plot(table.time, table.Q1, color=_VARIANT[key].colour, lw=0.8, label=_VARIANT[key].label)
    # The range stops short of the slot-start spikes; they are marked and stated.
    limit_with_marks([ax], [[table.Q1 for table in tables.values()]], [next(iter(tables.values())).time], "N m")
    ax.set_ylabel("$Q_1$ [N m]")
    ax.set_xlabel("time [s]")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85, ncol=2)
    figure.suptitle(f"Control torque: time-sharing against the optimal compromise{suffix}")
    paths.append(out_dir / "comparison_torque.png")
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)
    return paths
