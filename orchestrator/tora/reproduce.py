"""Reproduce the paper's section 4: the same time-shared task without and with SSGFPT.

Both runs go through the FMUs and the master; the metrics and the figures are
computed from the CSV files the runs write.
"""

from __future__ import annotations

import json
import os
import time as clock
from pathlib import Path
from typing import Mapping, Sequence

import pandas as pd

from ..observers import StopOnSignal
from ..protocol import steps_between
from .api import default_system, simulate
from .constants import AXES, DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, MODE_PARAMETER, MODES, UNITS
from .figures import write_figures
from .metrics import axis_metrics, cycle_table

__all__ = ["reproduce", "reproduce_and_report", "scenario_metrics", "summary_markdown"]

def reproduce(
    out_dir: Path = Path("results"),
    stop_time: float = DEFAULT_STOP_TIME,
    system: Path | None = None,
    parameters: Mapping[str, object] | None = None,
    progress: bool = True,
    observers: Sequence = (),
    workers: int = 2,
) -> dict:
    """Run both modes, write CSVs, figures, metrics.json and summary.md into out_dir.

    With ``workers`` > 1 the two runs, and then the figures, go to that many worker
    processes (the machine has cores to spare; each run is single-threaded Python);
    ``observers`` then watch nothing but the progress, since the steps happen
    elsewhere.  With 1 everything runs here, observers included.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = Path(system) if system is not None else default_system()
    runs = {
        mode: dict(
            system=system,
            stop_time=stop_time,
            parameters={**(parameters or {}), MODE_PARAMETER: adaptive},
            output=out_dir / f"{mode}.csv",
        )
        for mode, adaptive in MODES.items()
    }
    if workers > 1:
        wall_times = _run_in_workers(runs, workers, progress, observers)
    else:
        wall_times = {}
        for mode, run in runs.items():
            began = clock.perf_counter()
            simulate(**run, record=False, progress=progress, progress_label=f"{mode:>12} ", observers=observers)
            wall_times[mode] = clock.perf_counter() - began
    frames = {mode: pd.read_csv(out_dir / f"{mode}.csv") for mode in MODES}
    metrics = scenario_metrics(frames, wall_times)
    metrics["scenario"] = {
        "system": str(system),
        "stop_time": stop_time,
        "parameters": {k: str(v) for k, v in (parameters or {}).items()},
    }
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (out_dir / "summary.md").write_text(summary_markdown(metrics))
    if workers > 1:
        figures = _figures_in_workers(out_dir, workers)
    else:
        tables = {mode: cycle_table(frame) for mode, frame in frames.items()}
        figures = write_figures(tables["non_adaptive"], tables["adaptive"], out_dir)
    metrics["figures"] = [str(p) for p in figures]
    return metrics


def _context():
    import multiprocessing

    # fork is the quick start on Linux; this process has loaded no FMU library.
    return multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")


def _pool(workers: int, shared=None):
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(
        max_workers=workers, mp_context=_context(), initializer=_adopt_counters, initargs=(shared,)
    )


_COUNTERS = None


def _adopt_counters(shared) -> None:
    """Worker start-up: keep the shared step counters (they can only be inherited)."""
    global _COUNTERS
    _COUNTERS = shared


def _run_in_workers(runs: dict, workers: int, progress: bool, observers: Sequence) -> dict[str, float]:
    """Both runs in worker processes, with one progress line for both.

    Ctrl-C reaches the workers too (same process group); each stops between two
    steps.  A signal only the parent received (e.g. SIGTERM) stops the workers the
    same way.
    """
    import signal
    from concurrent.futures import wait

    from ..observers import MultiProgress

    counters = _context().Array("q", len(runs))
    total = max(steps_between(0.0, run["stop_time"], DEFAULT_STEP_SIZE) for run in runs.values())
    display = MultiProgress(list(runs), total) if progress else None
    guards = [o for o in observers if hasattr(o, "received")]
    with _pool(workers, counters) as pool:
        futures = {mode: pool.submit(_run_one, run, slot) for slot, (mode, run) in enumerate(runs.items())}
        pending = set(futures.values())
        while pending:
            _, pending = wait(pending, timeout=0.1)
            if display is not None:
                display.draw({mode: counters[slot] for slot, mode in enumerate(runs)})
            if any(guard.received is not None for guard in guards):
                for process in list(pool._processes.values()):
                    os.kill(process.pid, signal.SIGINT)
                wait(pending, timeout=10)
                break
        if display is not None:
            display.close()
        return {mode: future.result() for mode, future in futures.items()}


def _run_one(run: dict, slot: int) -> float:
    """In a worker: one run, streamed to its CSV; returns its wall time."""
    from ..observers import StepCounter, StopOnSignal

    began = clock.perf_counter()
    with StopOnSignal() as guard:
        simulate(**run, record=False, observers=[guard, StepCounter(_COUNTERS, slot)])
    return clock.perf_counter() - began


def _figures_in_workers(out_dir: Path, workers: int) -> list[Path]:
    from .figures import FIGURES

    names = [name for name, _, _ in FIGURES]
    shares = [names[i::workers] for i in range(workers)]
    with _pool(workers) as pool:
        parts = list(pool.map(_draw_share, [out_dir] * workers, shares))
    drawn = {p.name: p for part in parts for p in part}
    return [drawn[name] for name in names]


def _draw_share(out_dir: Path, names: list[str]) -> list[Path]:
    tables = {mode: cycle_table(pd.read_csv(out_dir / f"{mode}.csv")) for mode in MODES}
    return write_figures(tables["non_adaptive"], tables["adaptive"], out_dir, only=names)


def scenario_metrics(frames: Mapping[str, pd.DataFrame], wall_times: Mapping[str, float]) -> dict:
    """Per mode and axis figures of merit; the non-adaptive run is measured on the
    adaptive run's adaptive cycles, so both are judged on the same steps."""
    tables = {mode: cycle_table(frame) for mode, frame in frames.items()}
    adaptive_steps = tables["adaptive"].adaptivity_on
    result: dict = {"modes": {}}
    for mode, table in tables.items():
        result["modes"][mode] = {
            "wall_time_s": wall_times.get(mode),
            "axes": {f"q{axis}": axis_metrics(table, axis, adaptive_steps) for axis in AXES},
        }
    ratios = {}
    for axis in AXES:
        name = f"q{axis}"
        na, ad = (result["modes"][m]["axes"][name] for m in ("non_adaptive", "adaptive"))
        ratios[name] = {
            key: (na[key] / ad[key] if ad[key] else float("inf"))
            for key in ("rms_own_slots", "max_slot_end_error", "acceleration_rms", "acceleration_median_abs")
        }
    result["improvement_non_adaptive_over_adaptive"] = ratios
    return result


def summary_markdown(metrics: dict) -> str:
    """A Markdown table of the metrics, one row per mode and axis."""
    units = {f"q{axis}": unit for axis, unit in UNITS.items()}
    lines = [
        "# SSGFPT reproduction: non-adaptive vs adaptive",
        "",
        "Errors e_i = qN_i - q_i per control cycle. 'Own slots': the cycles in which the axis",
        "is controlled. 'Slot end': the last cycle of each of the axis's slots. Acceleration",
        "RMS and median: realized minus desired acceleration over the cycles where the axis is",
        "controlled and adaptivity is on (the same cycles for the non-adaptive run). The RMS is",
        "dominated by the first adaptive cycles of each slot, where the deformation is still",
        "converging; the median shows the steady tracking of the desired acceleration.",
        "",
        "| mode | axis | RMS own slots | RMS whole run | max slot-end error | acceleration RMS | acceleration median | wall time [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for mode, data in metrics["modes"].items():
        for axis, m in data["axes"].items():
            lines.append(
                f"| {mode.replace('_', '-')} | {axis} | {m['rms_own_slots']:.3e} {units[axis]} "
                f"| {m['rms_whole_run']:.3e} {units[axis]} | {m['max_slot_end_error']:.3e} {units[axis]} "
                f"| {m['acceleration_rms']:.3e} | {m['acceleration_median_abs']:.3e} | {data['wall_time_s']:.2f} |"
            )
    lines += [
        "",
        "| axis | RMS own slots ratio | slot-end error ratio | acceleration RMS ratio | acceleration median ratio |",
        "|---|---|---|---|---|",
    ]
    for axis, r in metrics["improvement_non_adaptive_over_adaptive"].items():
        lines.append(
            f"| {axis} | {r['rms_own_slots']:.1f}x | {r['max_slot_end_error']:.1f}x | {r['acceleration_rms']:.1f}x "
            f"| {r['acceleration_median_abs']:.1f}x |"
        )
    lines.append("")
    lines.append("Ratios: non-adaptive divided by adaptive (larger means SSGFPT helps more).")
    return "\n".join(lines) + "\n"


def reproduce_and_report(
    out_dir: Path, stop_time: float, system: Path | None, parameters: Mapping[str, object], progress: bool = True
) -> str:
    """``tora-cosim reproduce``: run it (Ctrl-C and SIGTERM stop it cleanly) and return
    the summary to print."""
    with StopOnSignal() as guard:
        metrics = reproduce(out_dir, stop_time, system, parameters, progress=progress, observers=[guard])
    summary = (Path(out_dir) / "summary.md").read_text().strip()
    return (f"{summary}\n\nwritten to {out_dir}/: {', '.join(f'{mode}.csv' for mode in MODES)}, metrics.json, "
            f"summary.md, {len(metrics['figures'])} figures (fig03..fig12)")
