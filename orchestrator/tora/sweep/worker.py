"""One run of a sweep, on a Dask worker: simulate, measure, never raise."""

from __future__ import annotations

import os
import time as clock
from pathlib import Path
from typing import Mapping

import numpy as np

from ...observers import Recorder
from ...protocol import MasterError, StepFailed
from ..api import simulate
from ..constants import AXES
from ..metrics import axis_metrics, cycle_table
from ..renamed_environment import adopt_renamed_variables
from .spec import MEAN_METRICS

__all__ = ["executing_seconds", "exit_at_once", "one_line", "run_metrics", "run_point", "system_file_name"]


def run_metrics(frame) -> dict[str, float]:
    """The metrics of one run (a result DataFrame or columns): axis_metrics of every axis
    (adaptive_steps=None) and the mean over the axes of the first five (NaN if an axis
    has none)."""
    table = cycle_table(frame)
    row: dict[str, float] = {}
    for axis in AXES:
        for name, value in axis_metrics(table, axis, adaptive_steps=None).items():
            row[f"q{axis}_{name}"] = value
    for name in MEAN_METRICS:
        row[f"mean_{name}"] = float(np.mean([row[f"q{axis}_{name}"] for axis in AXES]))
    return row


def system_file_name(digest: str) -> str:
    """The name of the system file in a worker's local directory."""
    return f"tora-sweep-{digest[:16]}.ssp"


def _system_path(task: Mapping[str, object]) -> Path:
    """The sweep's copy of the system file: ``task["system_path"]`` (a local cluster's
    workers share the client's disk), else ``task["system_file"]`` in this worker's
    local directory (uploaded by the sweep)."""
    if task.get("system_path"):
        path = Path(str(task["system_path"]))
    else:
        from distributed import get_worker

        path = Path(get_worker().local_directory) / str(task["system_file"])
    if not path.exists():
        raise MasterError(f"{path.name}: the system file did not reach this worker")
    return path


def one_line(error: BaseException) -> str:
    """An error as one line: our own errors by their message, others with their type."""
    text = " ".join(str(error).split())
    if not isinstance(error, (MasterError, StepFailed)) or not text:
        text = f"{type(error).__name__}: {text}" if text else type(error).__name__
    return text if len(text) <= 400 else text[:397] + "..."


def executing_seconds(dask_worker) -> dict[str, float]:
    """On a worker (``client.run``): how long each task it executes has been running,
    from the worker's own start times (a task queued behind another is not running)."""
    from distributed.metrics import time

    now = time()
    seconds = {}
    for key in list(dask_worker.active_keys):
        task = dask_worker.state.tasks.get(key)
        if task is not None and task.start_time:
            seconds[key] = now - task.start_time
    return seconds


async def exit_at_once(dask_worker) -> None:
    """On a worker (``client.run``): end the process now; the way to stop a run that
    hangs inside an FMU (its nanny, if any, starts a fresh worker).  A coroutine:
    ``client.run(..., wait=False)`` accepts nothing else, and it runs on the worker's
    event loop, not in the thread that hangs."""
    os._exit(70)


#: Set for the workers of a local cluster: the folder their temporary files go to.
SCRATCH_VARIABLE = "TORA_COSIM_SWEEP_SCRATCH"


def _use_sweep_scratch() -> None:
    """Temporary files (extracted FMUs) into the sweep's scratch folder, which the
    sweep removes even if this worker is killed.  A forked worker inherits its
    parent's cached ``tempfile.tempdir``, so TMPDIR alone would not do."""
    import tempfile

    scratch = os.environ.get(SCRATCH_VARIABLE)
    if scratch and tempfile.tempdir != scratch and os.path.isdir(scratch):
        tempfile.tempdir = scratch


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except Exception:
        return f"pid {os.getpid()}"


def run_point(task: Mapping[str, object], system: str | os.PathLike | None = None) -> dict:
    """Run one point and return its result columns: metrics, wall times, the worker and
    the status.  Never raises for a failing run.  On a worker the system file is the
    sweep's copy (see :func:`_system_path`); ``system`` names a file directly instead."""
    began = clock.perf_counter()
    adopt_renamed_variables()  # a worker started apart from the sweep has its own environment
    _use_sweep_scratch()
    result: dict[str, object] = {"worker": _worker_name()}
    try:
        path = Path(system) if system is not None else _system_path(task)
        # The rows as plain arrays, not a DataFrame: a worker then never imports pandas.
        recorder = Recorder()
        simulating = clock.perf_counter()
        simulate(
            path,
            stop_time=task["stop_time"],
            step_size=task["step_size"],
            parameters=task["parameters"],
            algorithm=task["algorithm"],
            parameter_set=task.get("parameter_set"),
            record=False,
            observers=[recorder],
        )
        result["sim_wall_time"] = clock.perf_counter() - simulating
        result.update(run_metrics(recorder.to_columns()))
        result["status"] = "ok"
    except Exception as error:  # every failure of a run is a row, not an abort
        result["status"] = f"failed: {one_line(error)}"
    result["wall_time"] = clock.perf_counter() - began
    return result
