"""The robustness study's figures and summary (orchestrator/tora/noise_study.py).

* ``noise_tracking``: per axis (columns) the largest slot-end |e| and the whole-run RMS
  (rows) against sigma, both modes and both responses: the median over the seeds as a
  line, the band from the smallest to the largest seed's value shaded;
* ``noise_remedies``: per axis the worst seed's slot-end ratio non-adaptive / adaptive
  (the 10x line marked) and the adaptive / non-adaptive whole-run RMS (1 marked)
  against sigma, without and with each remedy;
* ``noise_ac_map``: the sigma x Ac map, from the runs without a remedy and those that
  divide every axis's Ac (noise_study.AC_DIVISORS): per cell the worst seed's slot-end
  ratio non-adaptive / adaptive (smallest over the axes; the cells with >= 10x marked)
  and the adaptive / non-adaptive whole-run RMS (median over the seeds, largest over
  the axes; the cells where adaptive is worse marked).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .claims import TEN
from .constants import AXES, UNITS
from .style import COLUMN_WIDTH, FONT_SIZE, new_figure, save

__all__ = ["ac_map", "draw_study", "study_markdown"]

COLOURS = {"non_adaptive": "0.45", "adaptive": "tab:blue"}
STYLES = {"measured": "-", "velocity": "--"}
REMEDY_COLOURS = ("tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")


def _grid(rows: int):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": FONT_SIZE, "axes.titlesize": FONT_SIZE, "axes.labelsize": FONT_SIZE,
        "xtick.labelsize": FONT_SIZE - 1, "ytick.labelsize": FONT_SIZE - 1, "legend.fontsize": FONT_SIZE - 1,
        "lines.linewidth": 0.8, "axes.linewidth": 0.5,
    })
    figure, axes = plt.subplots(rows, len(AXES), figsize=(2 * COLUMN_WIDTH, 1.9 * rows + 0.6), sharex=True,
                                squeeze=False)
    figure.subplots_adjust(left=0.08, right=0.98, top=0.84, bottom=0.1, wspace=0.3, hspace=0.18)
    for column, axis in enumerate(AXES):
        axes[0][column].set_title(f"q{axis}")
    return figure, axes


def _log_scales(ax) -> None:
    """Log x (sigma > 0) and log y where the panel has a positive value (an axis without
    a slot in a short run has none: its panel stays linear and empty)."""
    ax.set_xscale("log")
    values = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    if any(np.any(np.isfinite(v) & (v > 0)) for v in values):
        ax.set_yscale("log")


def _spread(frame, column: str):
    """sigma, median, min, max over the seeds."""
    grouped = frame.groupby("sigma")[column]
    return (np.asarray(grouped.median().index, dtype=float), grouped.median().to_numpy(),
            grouped.min().to_numpy(), grouped.max().to_numpy())


def draw_study(frame, folder: Path, ac_divisors: Mapping[str, int]) -> list[Path]:
    """The figures into ``folder`` (the map from the remedies named in ``ac_divisors``:
    name -> what they divide Ac by); returns their files."""
    ok = frame[frame["status"] == "ok"]
    folder = Path(folder)
    return (_draw_tracking(ok, folder / "noise_tracking") + _draw_remedies(ok, folder / "noise_remedies")
            + _draw_ac_map(ok, folder / "noise_ac_map", ac_divisors))


def _draw_tracking(ok, stem: Path) -> list[Path]:
    figure, axes = _grid(2)
    base = ok[ok["remedy"] == "none"]
    for column, axis in enumerate(AXES):
        for row, (metric, label) in enumerate((("end", "largest slot-end |e|"), ("rms", "whole-run RMS of e"))):
            ax = axes[row][column]
            for response, style in STYLES.items():
                for mode, colour in COLOURS.items():
                    rows = base[(base["response"] == response) & (base["mode"] == mode)]
                    if rows.empty:
                        continue
                    sigma, median, low, high = _spread(rows, f"{metric}_q{axis}")
                    ax.plot(sigma, median, ls=style, color=colour, marker="o", ms=2,
                            label=f"{mode.replace('_', '-')}, {response}")
                    ax.fill_between(sigma, low, high, color=colour, alpha=0.18, lw=0)
            _log_scales(ax)
            ax.set_ylabel(f"{label} [{UNITS[axis]}]")
            if row == 1:
                ax.set_xlabel("σ of the measured response [rad/s²]")
    axes[0][0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.12), ncol=4, frameon=False)
    return save(figure, stem)


def _draw_remedies(ok, stem: Path) -> list[Path]:
    figure, axes = _grid(2)
    reference = ok[(ok["remedy"] == "none") & (ok["response"] == "measured") & (ok["mode"] == "non_adaptive")]
    remedies = list(dict.fromkeys(ok["remedy"]))
    for column, axis in enumerate(AXES):
        for index, remedy in enumerate(remedies):
            adaptive = ok[(ok["remedy"] == remedy) & (ok["response"] == "measured") & (ok["mode"] == "adaptive")]
            paired = reference.merge(adaptive, on=["sigma", "seed"], suffixes=("_na", "_ad"))
            if paired.empty:
                continue
            paired["ratio"] = paired[f"end_q{axis}_na"] / paired[f"end_q{axis}_ad"]
            paired["rms_ratio"] = paired[f"rms_q{axis}_ad"] / paired[f"rms_q{axis}_na"]
            worst = paired.groupby("sigma")["ratio"].min()
            rms = paired.groupby("sigma")["rms_ratio"].median()
            colour = "black" if remedy == "none" else REMEDY_COLOURS[index % len(REMEDY_COLOURS)]
            label = "no remedy" if remedy == "none" else remedy.replace("_", " ")
            axes[0][column].plot(worst.index, worst.to_numpy(), color=colour, marker="o", ms=2, label=label)
            axes[1][column].plot(rms.index, rms.to_numpy(), color=colour, marker="o", ms=2)
        for row, (level, label) in enumerate(((TEN, "slot-end |e| non-ad. / ad., worst seed"),
                                              (1.0, "RMS adaptive / non-adaptive"))):
            ax = axes[row][column]
            _log_scales(ax)
            ax.axhline(level, color="0.3", lw=0.6, ls=":")
            ax.set_ylabel(label)
        axes[1][column].set_xlabel("σ of the measured acceleration [rad/s²]")
    axes[0][0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.12), ncol=6, frameon=False)
    return save(figure, stem)


def ac_map(ok, ac_divisors: Mapping[str, int]) -> tuple[list[float], list[int], np.ndarray, np.ndarray]:
    """The sigma x Ac map of the ok rows: sigmas, Ac divisors (1: no remedy) and two
    matrices (divisor x sigma): the worst seed's slot-end ratio non-adaptive / adaptive,
    smallest over the axes, and the median adaptive / non-adaptive RMS, largest over the
    axes (NaN where a cell has no runs)."""
    reference = ok[(ok["remedy"] == "none") & (ok["response"] == "measured") & (ok["mode"] == "non_adaptive")]
    rows = {1: "none", **{divisor: name for name, divisor in sorted(ac_divisors.items(), key=lambda item: item[1])
                          if name in set(ok["remedy"])}}
    sigmas = sorted(float(s) for s in reference["sigma"].unique())
    ratio = np.full((len(rows), len(sigmas)), np.nan)
    rms = np.full_like(ratio, np.nan)
    for i, remedy in enumerate(rows.values()):
        adaptive = ok[(ok["remedy"] == remedy) & (ok["response"] == "measured") & (ok["mode"] == "adaptive")]
        paired = reference.merge(adaptive, on=["sigma", "seed"], suffixes=("_na", "_ad"))
        for sigma, cell in paired.groupby("sigma"):
            j = sigmas.index(float(sigma))
            ratio[i, j] = min((cell[f"end_q{a}_na"] / cell[f"end_q{a}_ad"]).min() for a in AXES)
            rms[i, j] = max(float(np.median(cell[f"rms_q{a}_ad"] / cell[f"rms_q{a}_na"])) for a in AXES)
    return sigmas, list(rows), ratio, rms


def _draw_ac_map(ok, stem: Path, ac_divisors: Mapping[str, int]) -> list[Path]:
    from matplotlib.colors import LogNorm

    sigmas, divisors, ratio, rms = ac_map(ok, ac_divisors)
    if len(divisors) < 2 or not sigmas:
        return []  # no Ac remedy in this study: no map
    figure, axes = new_figure(2, 4.6, sharex=True)
    figure.set_size_inches(1.3 * COLUMN_WIDTH, 4.6)
    figure.subplots_adjust(left=0.15, right=0.84, top=0.95, bottom=0.14, hspace=0.16)
    panels = ((axes[0], ratio, "slot-end |e| non-ad. / ad.", "viridis", lambda v: v >= TEN, f"≥{TEN:g}"),
              (axes[1], rms, "RMS ad. / non-ad.", "magma_r", lambda v: v > 1.0, "worse"))
    for ax, matrix, label, cmap, marked, mark in panels:
        finite = matrix[np.isfinite(matrix) & (matrix > 0)]
        norm = LogNorm(vmin=finite.min(), vmax=max(finite.max(), finite.min() * 1.01)) if finite.size else None
        mesh = ax.pcolormesh(np.arange(len(sigmas) + 1), np.arange(len(divisors) + 1), np.ma.masked_invalid(matrix),
                             cmap=cmap, norm=norm)
        figure.colorbar(mesh, ax=ax, label=label, fraction=0.07, pad=0.03)
        for (i, j), value in np.ndenumerate(matrix):
            if np.isfinite(value) and value > 0 and marked(value):
                red, green, blue, _ = mesh.cmap(mesh.norm(value))
                ink = "black" if 0.299 * red + 0.587 * green + 0.114 * blue > 0.5 else "white"
                ax.text(j + 0.5, i + 0.5, mark, ha="center", va="center", fontsize=FONT_SIZE - 3, color=ink)
        ax.set_yticks(np.arange(len(divisors)) + 0.5, ["Ac" if d == 1 else f"Ac / {d}" for d in divisors])
    axes[0].set_title(f"worst seed and axis; ≥{TEN:g}: the adaptive advantage kept", fontsize=FONT_SIZE - 1)
    axes[1].set_title("median seed, worst axis; worse: adaptive worse than none", fontsize=FONT_SIZE - 1)
    axes[-1].set_xticks(np.arange(len(sigmas)) + 0.5, [f"{s:.2g}" for s in sigmas], rotation=90)
    axes[-1].set_xlabel("σ of the measured acceleration [rad/s²]")
    return save(figure, stem)


def _sigma(value, missing: str) -> str:
    return missing if value is None else f"{value:.3g}"


def study_markdown(claim: dict, metrics: dict, scenario: str, stop_time: float) -> str:
    """robustness/summary.md: the claim, the responses' and the remedies' table, the runs."""
    measured = claim["measured"]
    runs = metrics["runs"]
    lines = [
        "# SSGFPT under sensor noise: the robustness study",
        "",
        f"Scenario `{scenario}`, {stop_time:g} s, Gauss–Seidel, the sensed loop (plant → ToraSensor → controller); "
        f"{runs['total']} runs ({runs['failed']} failed), {runs['seeds']} sensor seeds per point, σ = "
        + ", ".join(f"{s:.3g}" for s in runs["sigmas"]) + " rad/s² (acceleration-equivalent).",
        "",
        f"`noise_tolerance` **{'holds' if claim['holds'] else 'does not hold'}**: {claim['summary']}.",
        "",
        f"Criterion: {claim['criterion']}.",
        "",
        "| response / remedy | tolerance σ (≥10x slot-end, every axis and seed) [rad/s²] "
        "| adaptive worse from σ [rad/s²] (q1, q2, q3) |",
        "|---|---|---|",
    ]

    def row(name: str, data: dict) -> str:
        per_axis = ", ".join(_sigma(data["worse_sigma_per_axis"][f"q{axis}"], "never") for axis in AXES)
        lost = data["advantage_lost_sigma"]
        tolerance = _sigma(data["tolerance_sigma"], "below the grid") + (f" (lost at {lost:.3g})" if lost else "")
        if data["tolerance_sigma_interpolated"] not in (None, data["tolerance_sigma"]):
            tolerance += f", about {data['tolerance_sigma_interpolated']:.3g}"
        return f"| {name} | {tolerance} | {_sigma(data['worse_sigma'], 'never')} ({per_axis}) |"

    for response, data in measured["responses"].items():
        lines.append(row(f"{response} (no remedy)", data))
    for remedy, data in measured["remedies"].items():
        best = " **(best)**" if remedy == measured["best_remedy"] else ""
        settings = metrics["remedies"].get(remedy, {}).get("settings", {})
        values = ", ".join(f"{name} = {value:g}" for name, value in settings.items())
        lines.append(row(f"measured + {remedy}{best}: {data['description']}" + (f" ({values})" if values else ""), data))
    lines += ["", "'below the grid': the advantage is lost already at the smallest σ; 'never': adaptive is not "
              "worse at any σ of the grid; 'lost at': the next σ of the grid, where the advantage is gone (the "
              "threshold lies between the two).", "", "The issue's expectations:", ""]
    lines += [f"* {e['check']}: {'holds' if e['holds'] else 'does not hold'} "
              f"({', '.join(f'{k} {v:.3g}' for k, v in e['measured'].items())})" for e in measured["expectations"]]
    lines += ["", "Figures: " + ", ".join(Path(path).name for path in metrics["figures"]), ""]
    return "\n".join(lines)
