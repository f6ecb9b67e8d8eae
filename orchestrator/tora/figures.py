"""The paper's Figs. 3-12, redrawn from two runs (non-adaptive above, adaptive below,
one y-range for both), and the list of every figure of a scenario folder.

Slots are background bands labelled by axis; the tracking-error figures add |e| of
both modes on a log scale; panels that limit their range mark what lies beyond it.
The figures beyond the paper's are in :mod:`.supplementary_figures`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from .constants import ACCELERATION_UNITS, MODES, UNITS
from .metrics import CycleTable
from .style import envelope, limit_with_marks, new_figure, outside_legend, save, shade_slots

__all__ = ["FIGURES", "draw_jobs", "figure_jobs", "write_figures"]

COLOURS = {1: ("black", "tab:red"), 2: ("tab:blue", "tab:purple"), 3: ("tab:green", "tab:olive")}
MODE_LABELS = {"non_adaptive": "non-adaptive", "adaptive": "adaptive (SSGFPT)"}
MODE_STYLES = {"non_adaptive": dict(color="0.45", lw=0.6), "adaptive": dict(color="tab:red", lw=0.6)}


def _two_modes(tables: Mapping[str, CycleTable], title: str, ylabel: str, draw: Callable, clip_unit: str | None,
               extra_log: Callable | None = None):
    rows = 3 if extra_log else 2
    figure, axes = new_figure(rows, 1.45 * rows + 0.9)
    figure.subplots_adjust(left=0.17, right=0.97, top=0.87 if rows == 2 else 0.9, bottom=0.2 if rows == 2 else 0.15,
                           hspace=0.42)
    drawn = []
    for ax, mode in zip(axes, MODES):
        table = tables[mode]
        shade_slots(ax, table.time, table.active_axis)
        drawn.append(draw(ax, table))
        ax.set_title(MODE_LABELS[mode], loc="left", pad=7)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3, alpha=0.5)
    pair = axes[:2]
    if clip_unit is not None:
        limit_with_marks(pair, drawn, [tables[m].time for m in MODES], clip_unit)
    else:
        low = min(ax.get_ylim()[0] for ax in pair)
        high = max(ax.get_ylim()[1] for ax in pair)
        for ax in pair:
            ax.set_ylim(low, high)
    if extra_log:
        extra_log(axes[2])
        axes[2].grid(True, which="both", lw=0.3, alpha=0.5)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle(title, fontsize=8)
    outside_legend(figure, axes)
    return figure


def _tracking(axis: int):
    def draw(ax, table: CycleTable):
        nominal, actual = COLOURS[axis]
        ax.plot(*envelope(table.time, table.qN[axis]), color=nominal, lw=0.9, label=f"$q_{axis}^N$ (nominal)")
        ax.plot(*envelope(table.time, table.q[axis]), color=actual, lw=0.7, label=f"$q_{axis}$ (actual)")
        return [table.qN[axis], table.q[axis]]

    return f"Tracking of q{axis}", f"$q_{axis}$ [{UNITS[axis]}]", draw, None, None


def _error(axis: int, tables: Mapping[str, CycleTable]):
    def draw(ax, table: CycleTable):
        ax.plot(*envelope(table.time, table.error(axis)), color=COLOURS[axis][0], lw=0.7, label=f"$e_{axis} = q_{axis}^N - q_{axis}$")
        ax.axhline(0.0, color="0.6", lw=0.4)
        return [table.error(axis)]

    def log_panel(ax):
        shade_slots(ax, tables["adaptive"].time, tables["adaptive"].active_axis, label=False)
        for mode in MODES:
            table = tables[mode]
            magnitude = np.abs(table.error(axis))
            ax.semilogy(*envelope(table.time, np.where(magnitude > 0, magnitude, np.nan)), label=f"|e| {MODE_LABELS[mode]}",
                        **MODE_STYLES[mode])
        ax.set_ylabel(f"$|e_{axis}|$ [{UNITS[axis]}]")
        ax.set_title("both modes, log scale", loc="left", pad=7)

    return f"Tracking error of q{axis}", f"$e_{axis}$ [{UNITS[axis]}]", draw, None, log_panel


def _torque():
    def draw(ax, table: CycleTable):
        ax.plot(*envelope(table.time, table.Q1), color="tab:red", lw=0.6, label="$Q_1$")
        return [table.Q1]

    return "Control torque Q1", "$Q_1$ [N m]", draw, "N m", None


def _accelerations(axis: int):
    def draw(ax, table: CycleTable):
        desired = np.where(table.active_axis == axis, table.ddq_des, np.nan)
        nominal, actual = COLOURS[axis]
        ax.plot(*envelope(table.time, table.realized[axis]), color=actual, lw=0.6, label=f"realized $\\ddot q_{axis}$")
        ax.plot(*envelope(table.time, desired), color=nominal, lw=0.8, label=f"desired $\\ddot q_{axis}^{{Des}}$ (own slots)")
        return [table.realized[axis], desired]

    unit = ACCELERATION_UNITS[axis]
    return f"Desired and realized acceleration of q{axis}", f"$\\ddot q_{axis}$ [{unit}]", draw, unit, None


def _paper_figure(number: int, tables: Mapping[str, CycleTable]):
    if 3 <= number <= 5:
        return _tracking(number - 2)
    if 6 <= number <= 8:
        return _error(number - 5, tables)
    if number == 9:
        return _torque()
    return _accelerations(number - 9)


_TITLES = ["Tracking of q1", "Tracking of q2", "Tracking of q3", "Tracking error of q1", "Tracking error of q2",
           "Tracking error of q3", "Control torque Q1", "Desired and realized acceleration of q1",
           "Desired and realized acceleration of q2", "Desired and realized acceleration of q3"]
#: (file stem, title, paper figure number) of the paper's Figs. 3-12.
FIGURES: list[tuple[str, str, int]] = [
    (f"fig{number:02d}_{title.lower().replace(' ', '_')}", f"Fig. {number}: {title}", number)
    for number, title in zip(range(3, 13), _TITLES)
]


def write_figures(tables: Mapping[str, CycleTable], out_dir: Path, only: list[str] | None = None) -> list[Path]:
    """Draw the paper's ten figures (or those whose stem is in ``only``) into out_dir,
    as PDF and PNG; returns the paths."""
    paths = []
    for stem, title, number in FIGURES:
        if only is not None and stem not in only:
            continue
        _, ylabel, draw, clip_unit, extra = _paper_figure(number, tables)
        figure = _two_modes(tables, title, ylabel, draw, clip_unit, extra)
        paths += save(figure, Path(out_dir) / stem)
    return paths


def figure_jobs(folder: Path, system: Path, parameters: Mapping[str, object] | None = None) -> list[tuple]:
    """Every figure of a scenario folder as a picklable job (kind, folder, stem, ...)."""
    from .supplementary_figures import EXTRA_FIGURES

    jobs = [("paper", str(folder), stem) for stem, _, _ in FIGURES]
    jobs += [("extra", str(folder), stem, str(system), dict(parameters or {})) for stem in EXTRA_FIGURES]
    return jobs


_TABLES: dict[str, dict[str, CycleTable]] = {}


def _tables_of(folder: str) -> dict[str, CycleTable]:
    """The cycle tables of a folder's two runs, read once per process."""
    if folder not in _TABLES:
        import pandas as pd

        from .metrics import cycle_table

        _TABLES[folder] = {mode: cycle_table(pd.read_csv(Path(folder) / f"{mode}.csv")) for mode in MODES}
    return _TABLES[folder]


def draw_jobs(jobs: list[tuple]) -> list[Path]:
    """Draw the jobs of :func:`figure_jobs`; returns every file written."""
    from .supplementary_figures import write_extra_figure

    paths = []
    for job in jobs:
        kind, folder, stem = job[:3]
        tables = _tables_of(folder)
        if kind == "paper":
            paths += write_figures(tables, Path(folder), only=[stem])
        else:
            paths += write_extra_figure(stem, tables, Path(folder), Path(job[3]), job[4])
    _TABLES.clear()
    return paths
