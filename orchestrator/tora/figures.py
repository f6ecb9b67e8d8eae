"""The paper's Figs. 3-12, redrawn from two runs: non-adaptive above, adaptive below.

Every panel carries the active slot as a step line on a right-hand axis (1: q1,
2: q2, 3: q3), as the paper's figures do.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from .constants import ACCELERATION_UNITS, UNITS
from .metrics import CycleTable

__all__ = ["FIGURES", "write_figures"]

COLOURS = {1: ("black", "tab:red"), 2: ("tab:blue", "tab:purple"), 3: ("tab:green", "tab:olive")}


def _tracking(axis: int):
    def draw(ax, table: CycleTable):
        nominal, actual = COLOURS[axis]
        ax.plot(table.time, table.qN[axis], color=nominal, lw=1.2, label=f"$q_{axis}^N$ (nominal)")
        ax.plot(table.time, table.q[axis], color=actual, lw=1.0, label=f"$q_{axis}$ (actual)")
        ax.set_ylabel(f"$q_{axis}$ [{UNITS[axis]}]")

    return f"Tracking of q{axis}", draw


def _error(axis: int):
    def draw(ax, table: CycleTable):
        ax.plot(table.time, table.error(axis), color=COLOURS[axis][0], lw=1.0, label=f"$q_{axis}^N - q_{axis}$")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"tracking error [{UNITS[axis]}]")

    return f"Tracking error of q{axis}", draw


def _clip_spikes(ax, *series: np.ndarray) -> None:
    """Limit the y-range to the 0.2-99.8 % quantiles: the few-millisecond spikes at
    slot starts would otherwise flatten everything else (they run off the panel)."""
    values = np.concatenate([s[np.isfinite(s)] for s in series])
    if values.size:
        low, high = np.percentile(values, [0.2, 99.8])
        pad = 0.15 * (high - low or 1.0)
        ax.set_ylim(low - pad, high + pad)


def _torque():
    def draw(ax, table: CycleTable):
        ax.plot(table.time, table.Q1, color="tab:red", lw=0.8, label="$Q_1$")
        ax.set_ylabel("$Q_1$ [N m]")
        _clip_spikes(ax, table.Q1)

    return "Control torque Q1", draw


def _accelerations(axis: int):
    def draw(ax, table: CycleTable):
        desired = np.where(table.active_axis == axis, table.ddq_des, np.nan)
        nominal, actual = COLOURS[axis]
        ax.plot(table.time, table.realized[axis], color=actual, lw=0.8, label=f"realized $\\ddot q_{axis}$")
        ax.plot(table.time, desired, color=nominal, lw=1.0, label=f"desired $\\ddot q_{axis}^{{Des}}$ (own slots)")
        ax.set_ylabel(f"$\\ddot q_{axis}$ [{ACCELERATION_UNITS[axis]}]")
        _clip_spikes(ax, table.realized[axis], desired)

    return f"Desired and realized acceleration of q{axis}", draw


#: (file name, title, drawing function) for the paper's Figs. 3-12.
FIGURES: list[tuple[str, str, Callable]] = [
    (f"fig{number:02d}_{title.lower().replace(' ', '_')}.png", f"Fig. {number}: {title}", draw)
    for number, (title, draw) in zip(
        range(3, 13),
        [_tracking(1), _tracking(2), _tracking(3), _error(1), _error(2), _error(3), _torque()]
        + [_accelerations(1), _accelerations(2), _accelerations(3)],
    )
]


def write_figures(
    non_adaptive: CycleTable, adaptive: CycleTable, out_dir: Path, only: list[str] | None = None
) -> list[Path]:
    """Draw the ten figures (or those named in ``only``) into out_dir; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, title, draw in FIGURES:
        if only is not None and name not in only:
            continue
        # Fixed margins: a layout engine would cost as much as the drawing itself.
        figure, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
        figure.subplots_adjust(left=0.08, right=0.91, top=0.91, bottom=0.08, hspace=0.22)
        for ax, table, label in ((axes[0], non_adaptive, "non-adaptive"), (axes[1], adaptive, "adaptive (SSGFPT)")):
            draw(ax, table)
            ax.set_title(f"{label}", loc="left", fontsize=10)
            ax.grid(True, lw=0.3, alpha=0.6)
            slots = ax.twinx()
            slots.step(table.time, table.active_axis, where="post", color="tab:brown", lw=0.8, alpha=0.7)
            slots.set_ylim(0.5, 3.5)
            slots.set_yticks([1, 2, 3], ["q1", "q2", "q3"])
            slots.set_ylabel("active slot", color="tab:brown")
            handles, labels = ax.get_legend_handles_labels()
            handles.append(slots.get_lines()[0])
            labels.append("active slot")
            ax.legend(handles, labels, loc="upper right", fontsize=8, framealpha=0.85)
        axes[1].set_xlabel("time [s]")
        figure.suptitle(title)
        path = out_dir / name
        figure.savefig(path, dpi=110)
        plt.close(figure)
        paths.append(path)
    return paths
