"""``tora-cosim reproduce --stability-map``: where SSGFPT stops converging.

A grid of the adaptive gain Ac_j of one axis j x a model-error factor phi, run on Dask
(the sweep's LocalCluster on loopback, or a scheduler).  The factor scales the whole
approximate model against the exact plant: M_a, L_a, m_a, Theta_a, g_a = phi x
(M, L, m, Theta, g), so the paper's model is phi = 1.5 and phi = 1 is an exact model.
Scaling all five together keeps the model error one number: the response slope f' at
q1 = 0 is then phi^3 for q1 and q2 and phi^2 for q3 (docs/design.md, convergence
margin), and the iteration's slope dG/dr = 1 + F'(x*) Ac_j f' crosses -1 on the
curve Ac_j = -2/(F'(x*) f'(phi)), which the maps draw.

Per run: the axis's largest error at a slot end, and the median and the negative
share of the controller's contraction estimate over the axis's cycles.
"""

from __future__ import annotations

import time as clock
from pathlib import Path
from typing import Mapping

import numpy as np

from ..protocol import MasterError
from .api import simulate
from .constants import AXES, DEFAULT_STEP_SIZE, MODE_PARAMETER, UNITS
from .incomplete import incomplete_until_done
from .metrics import axis_metrics, contraction_metrics, cycle_table
from .provenance import resolved_parameters
from .scenarios import scenario_named
from .style import FORMATS
from .system import resolve_system

__all__ = ["DEFAULT_FACTORS", "DEFAULT_GAINS", "STABILITY_STOP_TIME", "stability_map", "stability_map_and_report"]

#: The default grid (it contains the paper's point Ac2 = -2, phi = 1.5) and run length:
#: two rotations of the slots, so every axis has two slots.
DEFAULT_GAINS = "-3:-0.5:6"
DEFAULT_FACTORS = "1:2:5"
STABILITY_STOP_TIME = 10.0
#: The approximate parameters the factor scales, and the exact ones they scale.
MODEL_PAIRS = (("M_a", "M"), ("L_a", "L"), ("m_a", "m"), ("Theta_a", "Theta"), ("g_a", "g"))
OUT_FOLDER = "stability_map"


def _grid(text: str | None, default: str, option: str) -> list[float]:
    from ..literals import parse_real
    from .sweep.spec import parse_values

    return [parse_real(v, f"{option} {text}") for v in parse_values(text or default, option)]


def map_point(task: Mapping[str, object]) -> dict:
    """One run of the map (on a worker): the axis's metrics; never raises."""
    from .sweep.worker import one_line

    began = clock.perf_counter()
    axis = int(task["axis"])
    row: dict[str, object] = {"gain": task["gain"], "factor": task["factor"]}
    try:
        frame = simulate(Path(str(task["system"])), stop_time=task["stop_time"], step_size=task["step_size"],
                         parameters=task["parameters"])
        table = cycle_table(frame)
        row.update({key: value for key, value in axis_metrics(table, axis).items()
                    if key in ("max_slot_end_error", "rms_whole_run", "acceleration_median_abs")})
        row.update(contraction_metrics(table, axis))
        row["status"] = "ok"
    except Exception as error:  # a failed run is a grey cell, not an abort
        row["status"] = f"failed: {one_line(error)}"
    row["wall_time"] = clock.perf_counter() - began
    return row


def stability_map(
    out_dir: Path = Path("results"),
    *,
    system: Path | None = None,
    axis: int = 2,
    gains: str | None = None,
    factors: str | None = None,
    stop_time: float | None = None,
    scenario: str = "independent",
    parameters: Mapping[str, object] | None = None,
    workers: int | None = None,
    client=None,
) -> dict:
    """Run the grid and draw the maps into out_dir/stability_map/; returns the rows
    and the files."""
    import pandas as pd

    if axis not in AXES:
        raise MasterError(f"--map-axis {axis}: choose one of {', '.join(map(str, AXES))}")
    system = resolve_system(system)
    gain_values = _grid(gains, DEFAULT_GAINS, "--map-gains")
    factor_values = _grid(factors, DEFAULT_FACTORS, "--map-factors")
    if any(f <= 0 for f in factor_values):
        raise MasterError("--map-factors: factors must be > 0")
    stop = STABILITY_STOP_TIME if stop_time is None else stop_time
    base = {**scenario_named(scenario).overrides, **(parameters or {}), MODE_PARAMETER: True}
    values = resolved_parameters(system, base)
    exact = values["plant"]
    tasks = []
    for factor in factor_values:
        for gain in gain_values:
            point = dict(base)
            point[f"controller.Ac{axis}"] = gain
            point.update({f"controller.{approx}": factor * exact[name] for approx, name in MODEL_PAIRS})
            tasks.append({"axis": axis, "gain": gain, "factor": factor, "system": str(system.resolve()),
                          "stop_time": stop, "step_size": DEFAULT_STEP_SIZE, "parameters": point})
    from .sweep.cluster import Cluster

    began = clock.perf_counter()
    folder = Path(out_dir) / OUT_FOLDER
    stale = [folder / "stability_map.csv", *(folder / f"stability_map.{extension}" for extension in FORMATS)]
    with incomplete_until_done(folder, stale, "tora-cosim reproduce --stability-map",
                               "running the map's co-simulations") as stage:
        cluster = Cluster(client, None, workers)
        try:
            futures = cluster.client.map(map_point, tasks, pure=False)
            rows = cluster.client.gather(futures)
        finally:
            cluster.close()
        stage.doing = "drawing the map"
        frame = pd.DataFrame(rows)
        frame.to_csv(folder / "stability_map.csv", index=False)
        paper = {"gain": values["controller"][f"Ac{axis}"],
                 "factor": values["controller"]["M_a"] / exact["M"]}
        from .supplementary_figures import ssgfpt_functions, x_star_of_fmu

        c = values["controller"]
        _, _, _, F_prime = ssgfpt_functions(c["Kc"], c["Dc"], c["Jc"])
        slope = float(F_prime(x_star_of_fmu(system, base)))
        files = _draw(frame, axis, gain_values, factor_values, paper, slope, folder / "stability_map")
    return {"rows": frame, "files": files, "paper_point": paper, "wall_time": clock.perf_counter() - began,
            "F_prime_x_star": slope, "stop_time": stop}


def edge_gain(axis: int, factor: float, slope: float) -> float:
    """The Ac_j where dG/dr = -1 at q1 = 0: -2/(F'(x*) f'(phi))."""
    return -2.0 / (slope * factor ** (2 if axis == 3 else 3))


def _edges(values: list[float]) -> np.ndarray:
    centres = np.asarray(values, dtype=float)
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def _draw(frame, axis: int, gains: list[float], factors: list[float], paper: dict, slope: float,
          stem: Path) -> list[Path]:
    from matplotlib.colors import LogNorm, Normalize

    from .style import COLUMN_WIDTH, new_figure, save

    figure, axes = new_figure(2, 5.2, sharex=True)
    figure.set_size_inches(COLUMN_WIDTH, 5.2)
    figure.subplots_adjust(left=0.17, right=0.84, top=0.93, bottom=0.1, hspace=0.35)
    x_edges, y_edges = _edges(gains), _edges(factors)
    ok = frame["status"] == "ok"
    panels = [("max_slot_end_error", f"largest |e{axis}| at a slot end [{UNITS[axis]}]", "viridis"),
              ("contraction_median", "median contraction estimate", "RdBu_r")]
    for ax, (column, label, cmap) in zip(axes, panels):
        matrix = np.full((len(factors), len(gains)), np.nan)
        for _, row in frame[ok].iterrows():
            matrix[factors.index(row["factor"]), gains.index(row["gain"])] = row[column]
        finite = matrix[np.isfinite(matrix)]
        if column == "max_slot_end_error" and finite.size and finite.min() > 0:
            norm = LogNorm(vmin=finite.min(), vmax=max(finite.max(), finite.min() * 1.01))
        else:
            norm = Normalize(vmin=-1.0, vmax=1.0)
        mesh = ax.pcolormesh(x_edges, y_edges, np.ma.masked_invalid(matrix), cmap=cmap, norm=norm)
        figure.colorbar(mesh, ax=ax, label=label, fraction=0.08, pad=0.03)
        curve = np.linspace(y_edges[0], y_edges[-1], 200)
        ax.plot([edge_gain(axis, f, slope) for f in curve], curve, color="black", lw=0.8, ls="--",
                label="theory: dG/dr = -1 at $q_1$ = 0")
        ax.plot([paper["gain"]], [paper["factor"]], marker="*", ms=7, color="gold", mec="black", mew=0.5, ls="none",
                label="the paper's point")
        for _, row in frame[~ok].iterrows():
            ax.text(row["gain"], row["factor"], "failed", ha="center", va="center", fontsize=5, color="tab:red")
        ax.set_xlim(x_edges[0], x_edges[-1])
        ax.set_ylim(y_edges[0], y_edges[-1])
        ax.set_ylabel("model-error factor φ")
    axes[-1].set_xlabel(f"$A_{{c{axis}}}$")
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2, frameon=False)
    return save(figure, stem)


def stability_map_and_report(out_dir: Path, *, progress: bool = True, **options) -> str:
    """The CLI's text: where the files are, and the paper's point in the map."""
    result = stability_map(out_dir, **options)
    frame = result["rows"]
    failed = int((frame["status"] != "ok").sum())
    paper = result["paper_point"]
    lines = [
        f"stability map: {len(frame)} runs of {result['stop_time']:g} s ({failed} failed) in "
        f"{result['wall_time']:.1f} s; paper's point Ac = {paper['gain']:g}, factor {paper['factor']:g}",
        *[f"  {path}" for path in result["files"]],
        f"  {Path(out_dir) / OUT_FOLDER / 'stability_map.csv'}",
    ]
    return "\n".join(lines)
