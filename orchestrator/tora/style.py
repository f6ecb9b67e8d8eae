"""One figure style for every plot of the project: single-column size, slots as
labelled background bands, y-ranges that never clip silently, legends outside the
data, PDF (vector) and PNG at PNG_DPI."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = [
    "COLUMN_WIDTH",
    "envelope",
    "PNG_DPI",
    "SLOT_COLOURS",
    "limit_with_marks",
    "new_figure",
    "outside_legend",
    "save",
    "shade_slots",
]

#: A journal's single column [in] and the PNG resolution (>= 200 dpi for print).
COLUMN_WIDTH = 3.5
PNG_DPI = 220
FONT_SIZE = 7
SLOT_COLOURS = {1: "#fde0c5", 2: "#d5e5f5", 3: "#dcefd6"}
FORMATS = ("pdf", "png")
#: Quantiles beyond which a panel's range does not stretch (the rest is marked).
CLIP_QUANTILES = (0.2, 99.8)


#: Long series are drawn as their min/max envelope over this many buckets (well above
#: the PNG's pixel width, so the picture and every extreme are unchanged).
PLOT_BUCKETS = 2000


def envelope(x: np.ndarray, y: np.ndarray, buckets: int = PLOT_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """The points of (x, y) that hold each bucket's minimum and maximum (NaN gaps kept)."""
    n = x.size
    if n <= 4 * buckets:
        return x, y
    size = -(-n // buckets)
    padded = np.concatenate([y, np.full(size * buckets - n, np.nan)]).reshape(buckets, size)
    gaps = np.isnan(padded)
    low = np.argmin(np.where(gaps, np.inf, padded), axis=1)
    high = np.argmax(np.where(gaps, -np.inf, padded), axis=1)
    base = np.arange(buckets) * size
    index = np.unique(np.concatenate([base + low, base + high, [0, n - 1]]))
    index = index[index < n]
    return x[index], y[index]


def new_figure(rows: int, height: float, sharey: bool = False, sharex: bool = True):
    """A single-column figure of ``rows`` panels, in the project's fonts."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": FONT_SIZE, "axes.titlesize": FONT_SIZE, "axes.labelsize": FONT_SIZE,
        "xtick.labelsize": FONT_SIZE - 1, "ytick.labelsize": FONT_SIZE - 1, "legend.fontsize": FONT_SIZE - 1,
        "lines.linewidth": 0.7, "axes.linewidth": 0.5,
    })
    figure, axes = plt.subplots(rows, 1, figsize=(COLUMN_WIDTH, height), sharex=sharex, sharey=sharey,
                                squeeze=False)
    return figure, list(axes[:, 0])


def shade_slots(ax, time: np.ndarray, active_axis: np.ndarray, label: bool = True) -> None:
    """Each slot as a background band in its axis's colour, labelled q1/q2/q3 at the top."""
    if not time.size:
        return
    change = np.flatnonzero(np.diff(active_axis) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [time.size - 1]])
    for start, end in zip(starts, ends):
        axis = int(active_axis[start])
        left, right = time[start], time[end]
        ax.axvspan(left, right, color=SLOT_COLOURS.get(axis, "0.9"), lw=0, zorder=0)
        if label and right > left:
            ax.text(0.5 * (left + right), 1.0, f"q{axis}", transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=FONT_SIZE - 2, color="0.35", clip_on=False)


def limit_with_marks(axes: Sequence, series_per_axis: Sequence[Sequence[np.ndarray]],
                     time_per_axis: Sequence[np.ndarray], unit: str,
                     bounds: tuple[float, float] | None = None) -> None:
    """One y-range for all ``axes``, from the 0.2-99.8 % quantiles of everything drawn;
    values beyond it are marked with triangles at the panel's edge, and each panel
    states its true extremes (nothing is clipped silently).  ``bounds`` fixes the
    range instead."""
    finite = [s[np.isfinite(s)] for group in series_per_axis for s in group]
    values = np.concatenate(finite) if finite else np.zeros(0)
    if not values.size:
        return
    if bounds is None:
        low, high = np.percentile(values, CLIP_QUANTILES)
        pad = 0.08 * (high - low or 1.0)
        low, high = low - pad, high + pad
    else:
        low, high = bounds
    for ax in axes:
        ax.set_ylim(low, high)
    for ax, group, time in zip(axes, series_per_axis, time_per_axis):
        above = np.zeros(time.size, dtype=bool)
        below = np.zeros(time.size, dtype=bool)
        peaks = []
        for series in group:
            good = np.isfinite(series)
            above |= good & (series > high)
            below |= good & (series < low)
            if good.any():
                peaks += [series[good].min(), series[good].max()]
        if above.any() or below.any():
            ax.plot(time[above], np.full(above.sum(), high), "^", ms=2.2, color="tab:red", clip_on=False, zorder=5)
            ax.plot(time[below], np.full(below.sum(), low), "v", ms=2.2, color="tab:red", clip_on=False, zorder=5)
            ax.text(0.995, 0.02, f"clipped ▲▼: {int(above.sum() + below.sum())} points, "
                    f"range {min(peaks):.3g} … {max(peaks):.3g} {unit}", transform=ax.transAxes, ha="right",
                    va="bottom", fontsize=FONT_SIZE - 2, color="tab:red",
                    bbox=dict(facecolor="white", edgecolor="none", alpha=0.8, pad=0.5))


def outside_legend(figure, axes: Sequence) -> None:
    """One legend for the figure, below the panels (never over the data)."""
    handles, labels, seen = [], [], set()
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels()):
            if text not in seen and not text.startswith("_"):
                seen.add(text)
                handles.append(handle)
                labels.append(text)
    if handles:
        figure.legend(handles, labels, loc="lower center", ncol=min(2, len(handles)), frameon=False,
                      bbox_to_anchor=(0.5, 0.0))


def save(figure, path_stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``path_stem``.pdf and .png (or the ``formats`` given); returns the paths.

    Each file is drawn into ``.NAME.part`` beside it and renamed, so an interrupted
    drawing never leaves a figure that looks whole."""
    import matplotlib.pyplot as plt

    paths = []
    for extension in formats:
        path = Path(path_stem).with_suffix(f".{extension}")
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".{path.name}.part")
        try:
            figure.savefig(partial, dpi=PNG_DPI, format=extension)
            os.replace(partial, path)
        finally:
            partial.unlink(missing_ok=True)
        paths.append(path)
    plt.close(figure)
    return paths
