"""The heatmap of a 2-D grid sweep: one panel per mode."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .plan import Plan
from .spec import DEFAULT_MODE

__all__ = ["label", "write_heatmap"]


def label(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_heatmap(plan: Plan, rows: Mapping[int, Mapping[str, object]], metric: str, path: Path) -> Path | None:
    """One panel per mode: the metric over the two grid axes (failed or missing cells
    grey); ``rows`` maps plan indices to rows."""
    axes_index = plan.heatmap_axes()
    if axes_index is None:
        return None
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    ix, iy = axes_index
    (x_name, x_values), (y_name, y_values) = plan.grid[ix], plan.grid[iy]
    matrices, failed = {}, {}
    for mode in plan.modes:
        matrices[mode] = np.full((len(y_values), len(x_values)), np.nan)
        failed[mode] = np.zeros((len(y_values), len(x_values)), dtype=bool)
    for index, row in rows.items():
        position, _, mode = plan.locate(index)
        i, j = position[iy], position[ix]
        if row.get("status") == "ok":
            value = row.get(metric)
            matrices[mode][i, j] = float(value) if value is not None else np.nan
        else:
            failed[mode][i, j] = True
    finite = np.concatenate([m[np.isfinite(m)] for m in matrices.values()])
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 100:
        norm = LogNorm(vmin=finite.min(), vmax=finite.max())
    elif finite.size:
        norm = Normalize(vmin=finite.min(), vmax=finite.max() if finite.max() > finite.min() else finite.min() + 1)
    else:
        norm = Normalize(0, 1)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    panels = len(plan.modes)
    width = max(4.5, 0.55 * len(x_values) + 2.5)
    height = max(3.5, 0.45 * len(y_values) + 1.8)
    figure, axs = plt.subplots(1, panels, figsize=(width * panels, height), squeeze=False, constrained_layout=True)
    annotate = len(x_values) * len(y_values) <= 150
    for ax, mode in zip(axs[0], plan.modes):
        matrix = matrices[mode]
        image = ax.imshow(matrix, origin="lower", aspect="auto", cmap=cmap, norm=norm, interpolation="nearest")
        step_x = max(1, len(x_values) // 12)
        step_y = max(1, len(y_values) // 12)
        ax.set_xticks(range(0, len(x_values), step_x), [label(v) for v in x_values[::step_x]], rotation=45, ha="right")
        ax.set_yticks(range(0, len(y_values), step_y), [label(v) for v in y_values[::step_y]])
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.set_title(metric if mode == DEFAULT_MODE else f"{metric} ({mode.replace('_', '-')})", fontsize=10)
        if annotate:
            for i in range(len(y_values)):
                for j in range(len(x_values)):
                    if failed[mode][i, j]:
                        ax.text(j, i, "failed", ha="center", va="center", fontsize=7, color="tab:red")
                    elif np.isfinite(matrix[i, j]):
                        shade = norm(matrix[i, j])
                        ax.text(j, i, f"{matrix[i, j]:.2e}", ha="center", va="center", fontsize=7,
                                color="black" if shade > 0.6 else "white")
        figure.colorbar(image, ax=ax, label=metric, shrink=0.9)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
