"""Reproduce the paper's section 4: the same time-shared task without and with SSGFPT,
in every named scenario (:mod:`.scenarios`), into ``results/<scenario>/``.

All runs go through the FMUs and the master; metrics, claims and figures are computed
from the CSV files the runs write.  A scenario's report is assembled from parts
(:data:`REPORT_PARTS`), each called with the scenario's :class:`ScenarioRun`: a part
adds entries to ``run.metrics`` (metrics.json; a claim appended to
``run.metrics["claims"]`` joins the summary's claims table, its ``"why"`` explains a
failure) and Markdown lines to ``run.sections`` (they follow the scenario's tables in
summary.md), so another comparison joins as one more part.
"""

from __future__ import annotations

import json
import os
import signal
import time as clock
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import pandas as pd

from ..observers import StopOnSignal
from ..protocol import steps_between
from ..stopping import StopAtOnce
from .api import simulate
from .claims import claims
from .comparison import compare, comparison_markdown
from .constants import AXES, DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, MODE_PARAMETER, MODES
from .incomplete import Stage, incomplete_until_done, write_whole
from .metrics import CycleTable, axis_metrics, contraction_metrics, cycle_table, error_extremes, torque_metrics
from .provenance import provenance, resolved_parameters
from .report import summary_markdown
from .scenarios import Scenario, selected_scenarios
from .system import resolve_system

__all__ = ["REPORT_PARTS", "ScenarioRun", "reproduce", "reproduce_and_report", "scenario_metrics", "stale_products"]

ALGORITHM = "gauss-seidel"


@dataclass
class ScenarioRun:
    """One scenario's runs, as the report parts see them."""

    scenario: Scenario
    out_dir: Path
    system: Path
    stop_time: float
    parameters: dict[str, object]  # the scenario's overrides with --set on top
    tables: dict[str, CycleTable]
    wall_times: dict[str, float]
    metrics: dict = field(default_factory=dict)
    sections: list[str] = field(default_factory=list)  # Markdown lines for summary.md


def _tracking_part(run: ScenarioRun) -> None:
    run.metrics.update(scenario_metrics(run.tables, run.wall_times))


def _claims_part(run: ScenarioRun) -> None:
    run.metrics["claims"] = claims(run.metrics["modes"])


def _contradiction_part(run: ScenarioRun) -> None:
    """How far the nominal motions are from what the conservation laws allow from rest
    (q2 = -q1, q3 = -mL sin q1/(m+M)), measured on the motions themselves."""
    import numpy as np

    plant = resolved_parameters(run.system, run.parameters).get("plant", {})
    table = run.tables["adaptive"]
    coupling = plant["m"] * plant["L"] / (plant["m"] + plant["M"])
    run.metrics["contradiction"] = {
        "dial_max_abs_qN1_plus_qN2_rad": float(np.max(np.abs(table.qN[1] + table.qN[2]))),
        "cart_max_abs_qN3_plus_mL_sin_qN1_over_m_plus_M_m": float(
            np.max(np.abs(table.qN[3] + coupling * np.sin(table.qN[1])))),
    }


def _provenance_part(run: ScenarioRun) -> None:
    run.metrics["provenance"] = provenance(
        run.system, scenario=run.scenario.name, step_size=DEFAULT_STEP_SIZE, stop_time=run.stop_time,
        algorithm=ALGORITHM, parameters=run.parameters,
    )
    run.metrics["scenario"] = {"name": run.scenario.name, "shows": run.scenario.shows,
                               "cannot_show": run.scenario.cannot_show}


def _comparison_part(run: ScenarioRun) -> None:
    """The four controllers of :mod:`.comparison` (the two time-sharing runs are this
    scenario's own), into out_dir/<scenario>/comparison/; its claim joins the others."""
    result = compare(
        run.scenario.name, run.out_dir / "comparison", run.stop_time, run.system.parent,
        existing_runs={"time_sharing_non_adaptive": run.out_dir / "non_adaptive.csv",
                       "time_sharing_ssgfpt": run.out_dir / "adaptive.csv"},
        parameters=run.parameters, system=run.system,
    )
    lines = comparison_markdown(result).splitlines()
    run.sections += ["", "### Time-sharing against the optimal compromise", *lines[1:]]
    run.metrics["claims"].append(result["claim"])
    run.metrics["comparison"] = {key: value for key, value in result.items() if key != "claim"}


#: The parts of a scenario's report, in order (each fills ``run.metrics``).
REPORT_PARTS: list[Callable[[ScenarioRun], None]] = [_tracking_part, _claims_part, _contradiction_part,
                                                     _provenance_part, _comparison_part]


def reproduce(
    out_dir: Path = Path("results"),
    stop_time: float = DEFAULT_STOP_TIME,
    system: Path | None = None,
    parameters: Mapping[str, object] | None = None,
    progress: bool = True,
    observers: Sequence = (),
    workers: int = 2,
    scenario: str | None = None,
) -> dict[str, dict]:
    """Run every scenario (or the one named) in both modes; write per scenario the
    CSVs, figures and metrics.json into out_dir/<scenario>/, and out_dir/summary.md.
    ``parameters`` (--set) apply on top of each scenario's overrides.

    With ``workers`` > 1 the runs, and then the figures, go to that many worker
    processes (each run is single-threaded); ``observers`` then watch nothing but the
    progress, since the steps happen elsewhere.  With 1 everything runs here.
    Returns scenario name -> its metrics.
    """
    out_dir = Path(out_dir)
    system = resolve_system(system)
    chosen = selected_scenarios(scenario)
    stale = stale_products(out_dir, [case.name for case in chosen])
    with incomplete_until_done(out_dir, stale, "tora-cosim reproduce", "running the co-simulations") as stage:
        return _reproduce(out_dir, stop_time, system, parameters, progress, observers, workers, chosen, stage)


def _reproduce(out_dir: Path, stop_time: float, system: Path, parameters: Mapping[str, object] | None,
               progress: bool, observers: Sequence, workers: int, chosen: list[Scenario],
               stage: Stage) -> dict[str, dict]:
    """:func:`reproduce` once the folder is marked incomplete; ``stage`` says what it does."""
    runs, settings = {}, {}
    for case in chosen:
        folder = out_dir / case.name
        folder.mkdir(parents=True, exist_ok=True)
        settings[case.name] = {**case.overrides, **(parameters or {})}
        for mode, adaptive in MODES.items():
            runs[f"{case.name}/{mode}"] = dict(
                system=system, stop_time=stop_time, step_size=DEFAULT_STEP_SIZE, algorithm=ALGORITHM,
                parameters={**settings[case.name], MODE_PARAMETER: adaptive}, output=folder / f"{mode}.csv",
            )
    if workers > 1:
        wall_times = _run_in_workers(runs, workers, progress, observers)
    else:
        wall_times = {}
        for label, run in runs.items():
            began = clock.perf_counter()
            simulate(**run, record=False, progress=progress, progress_label=f"{label:>28} ", observers=observers)
            wall_times[label] = clock.perf_counter() - began
    # From here on no FMU steps but in the comparison's runs (which guard themselves):
    # a stop signal ends the reading, the metrics and the figures at once.
    with StopAtOnce():
        for guard in observers:
            if isinstance(guard, StopOnSignal):
                guard.raise_if_received()  # came after the last step of the last run
        results: dict[str, dict] = {}
        scenario_runs = []
        stage.doing = "computing the metrics and the comparison"
        for case in chosen:
            folder = out_dir / case.name
            tables = {mode: cycle_table(pd.read_csv(folder / f"{mode}.csv")) for mode in MODES}
            run = ScenarioRun(case, folder, system, stop_time, settings[case.name], tables,
                              {mode: wall_times.get(f"{case.name}/{mode}") for mode in MODES})
            for part in REPORT_PARTS:
                part(run)
            scenario_runs.append(run)
        stage.doing = "drawing the figures"
        figures = _draw_figures([(run.out_dir, run.parameters) for run in scenario_runs], system, workers)
        stage.doing = "writing metrics.json and summary.md"
        for run in scenario_runs:
            run.metrics["figures"] = [str(p) for p in figures if p.parent == run.out_dir]
            (run.out_dir / "metrics.json").write_text(json.dumps(run.metrics, indent=2) + "\n")
            results[run.scenario.name] = run.metrics
        sections = {run.scenario.name: run.sections for run in scenario_runs}
        write_whole(out_dir / "summary.md", summary_markdown(results, sections))
    return results


def stale_products(out_dir: Path, scenarios: Sequence[str]) -> list[Path]:
    """What an earlier reproduce left of these scenarios: summary.md, metrics.json, the
    run CSVs, the figures and the comparison's files (removed before a new one writes)."""
    from .figures import FIGURES
    from .style import FORMATS
    from .supplementary_figures import EXTRA_FIGURES

    stale = [out_dir / "summary.md"]
    stems = [stem for stem, _, _ in FIGURES] + list(EXTRA_FIGURES)
    for name in scenarios:
        folder = out_dir / name
        stale += [folder / "metrics.json", *(folder / f"{mode}.csv" for mode in MODES)]
        stale += [folder / f"{stem}.{extension}" for stem in stems for extension in FORMATS]
        stale += [path for path in (folder / "comparison").glob("*") if path.suffix in (".csv", ".json", ".md", ".png")]
    return stale


def scenario_metrics(tables: Mapping[str, CycleTable], wall_times: Mapping[str, float | None]) -> dict:
    """Per mode and axis figures of merit; the non-adaptive run is measured on the
    adaptive run's adaptive cycles, so both are judged on the same steps."""
    adaptive_steps = tables["adaptive"].adaptivity_on
    result: dict = {"modes": {}}
    for mode, table in tables.items():
        result["modes"][mode] = {
            "wall_time_s": wall_times.get(mode),
            "torque": torque_metrics(table),
            "axes": {f"q{axis}": {**axis_metrics(table, axis, adaptive_steps), **error_extremes(table, axis),
                                  **contraction_metrics(table, axis)}
                     for axis in AXES},
        }
    ratios = {}
    for axis in AXES:
        name = f"q{axis}"
        na, ad = (result["modes"][m]["axes"][name] for m in ("non_adaptive", "adaptive"))
        ratios[name] = {
            key: (na[key] / ad[key] if ad[key] else float("inf"))
            for key in ("rms_own_slots", "rms_whole_run", "max_slot_end_error", "acceleration_rms",
                        "acceleration_median_abs")
        }
    result["improvement_non_adaptive_over_adaptive"] = ratios
    return result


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
    """All runs in worker processes, with one progress line for them.

    Ctrl-C reaches the workers too (same process group); each stops between two
    steps.  A signal only the parent received (e.g. SIGTERM) stops the workers the
    same way.
    """
    from concurrent.futures import wait

    from ..observers import MultiProgress

    counters = _context().Array("q", len(runs))
    total = max(steps_between(0.0, run["stop_time"], run["step_size"]) for run in runs.values())
    display = MultiProgress(list(runs), total) if progress else None
    guards = [o for o in observers if hasattr(o, "received")]
    with _pool(workers, counters) as pool:
        futures = {label: pool.submit(_run_one, run, slot) for slot, (label, run) in enumerate(runs.items())}
        pending = set(futures.values())
        while pending:
            _, pending = wait(pending, timeout=0.1)
            if display is not None:
                display.draw({label: counters[slot] for slot, label in enumerate(runs)})
            if any(guard.received is not None for guard in guards):
                for process in list(pool._processes.values()):
                    os.kill(process.pid, signal.SIGINT)
                wait(pending, timeout=10)
                break
        if display is not None:
            display.close()
        return {label: future.result() for label, future in futures.items()}


def _run_one(run: dict, slot: int) -> float:
    """In a worker: one run, streamed to its CSV; returns its wall time."""
    from ..observers import StepCounter, StopOnSignal

    began = clock.perf_counter()
    with StopOnSignal() as guard:
        simulate(**run, record=False, observers=[guard, StepCounter(_COUNTERS, slot)])
    return clock.perf_counter() - began


def _draw_figures(folders: list[tuple[Path, dict]], system: Path, workers: int) -> list[Path]:
    """Every figure of every scenario folder (with its parameters), shared out over the workers."""
    from .figures import draw_jobs, figure_jobs

    jobs = [job for folder, parameters in folders for job in figure_jobs(folder, system, parameters)]
    if workers <= 1:
        return draw_jobs(jobs)
    # Dealt round-robin: the shares take about as long as each other.
    shares = [jobs[i::workers] for i in range(workers)]
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=_stop_by_default)
    try:
        parts = list(pool.map(draw_jobs, shares))
    except BaseException:  # e.g. a stop signal: the drawing workers end now, not after their share
        processes = list(pool._processes.values())
        for process in processes:
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.join(timeout=1)
        for folder, _ in folders:  # what they were drawing (figures are renamed into place whole)
            for partial in Path(folder).glob(".*.part"):
                partial.unlink(missing_ok=True)
        raise
    pool.shutdown()
    return [path for part in parts for path in part]


def _stop_by_default() -> None:
    """A drawing worker's start-up: SIGTERM and SIGHUP end it, Ctrl-C (sent to the whole
    process group) is left to the parent, which ends the workers; the handlers forked
    from the parent would raise KeyboardInterrupt here, a traceback from an idle worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for number in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)


def reproduce_and_report(
    out_dir: Path, stop_time: float, system: Path | None, parameters: Mapping[str, object], progress: bool = True,
    scenario: str | None = None,
) -> str:
    """``tora-cosim reproduce``: run it (Ctrl-C and SIGTERM stop it cleanly) and return
    the summary to print."""
    with StopOnSignal() as guard:
        results = reproduce(out_dir, stop_time, system, parameters, progress=progress, observers=[guard],
                            scenario=scenario)
    summary = (Path(out_dir) / "summary.md").read_text().strip()
    written = ", ".join(f"{name}/ ({len(metrics['figures'])} figure files)" for name, metrics in results.items())
    return f"{summary}\n\nwritten to {out_dir}/: summary.md, {written}"
