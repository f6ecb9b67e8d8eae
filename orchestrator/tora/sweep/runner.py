"""Run a sweep: plan, resume from the journal, execute on Dask, write the tables."""

from __future__ import annotations

import hashlib
import math
import tempfile
import time as clock
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ...csvfile import LockedFile
from ..system import resolve_system
from .cluster import Cluster
from .heatmap import write_heatmap
from .journal import Journal, compact_journal, read_journal
from .plan import Plan, Run, SystemInfo, plan_runs
from .progress import SweepProgress
from .spec import (
    CSV_FILE,
    DEFAULT_METRIC,
    DEFAULT_OUT,
    DEFAULT_RUN_TIMEOUT,
    JOURNAL,
    LOCK_FILE,
    PARQUET_FILE,
    SweepError,
    SweepSpec,
    numeric_columns,
)
from .tables import Table, write_tables
from .worker import executing_seconds, exit_at_once, one_line, run_point, system_file_name

__all__ = ["SweepResult", "sweep"]


@dataclass
class SweepResult:
    """A finished (or interrupted) sweep: its table and what happened."""

    table: Table  # one row per run in plan order
    planned: int
    executed: int  # runs sent to the workers by this call
    reused: int  # finished rows taken from an earlier sweep into the same folder
    failed: int
    wall_time: float
    workers: int
    files: dict[str, Path] = field(default_factory=dict)
    duplicates: int = 0
    _frame: object = field(default=None, init=False, repr=False)

    @property
    def rows(self) -> list[dict[str, object]]:
        """The rows as dicts (column -> value, None where a run has no value)."""
        return self.table.rows

    @property
    def frame(self):
        """The table as a pandas DataFrame, as sweep.parquet reads (built on first use)."""
        if self._frame is None:
            self._frame = self.table.frame()
        return self._frame

    @property
    def ok(self) -> bool:
        return self.failed == 0 and len(self.table) == self.planned


def sweep(
    system: str | Path | None = None,
    spec: SweepSpec | None = None,
    *,
    out: str | Path = DEFAULT_OUT,
    metric: str = DEFAULT_METRIC,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
    connect_timeout: float = 30.0,
    timeout: float = DEFAULT_RUN_TIMEOUT,
    **options,
) -> SweepResult:
    """Plan, run (resuming from ``out``) and write a sweep; see :mod:`orchestrator.tora.sweep`.

    The runs are a :class:`SweepSpec` or its fields as keyword options.  Give a Dask ``client`` to reuse a cluster, else ``scheduler`` (an
    address) or ``workers`` (a LocalCluster of that many single-threaded processes,
    default: one per core) is used and closed again.  A run that executes longer
    than ``timeout`` seconds becomes a ``failed: timeout`` row and its worker is
    restarted.  The output folder is locked while the sweep writes it.
    """
    if not (math.isfinite(timeout) and timeout > 0):
        raise SweepError(f"--timeout {timeout!r}: expected a positive number of seconds")
    if metric not in numeric_columns():
        raise SweepError(f"--metric {metric!r}: choose one of {', '.join(numeric_columns())}")
    path = resolve_system(system)
    info = SystemInfo.read(path)
    plan = plan_runs(info, SweepSpec.of(spec, **options))
    out_dir = Path(out)
    lock = LockedFile(out_dir / LOCK_FILE, truncate=False, what="sweep folder")
    try:
        return _locked_sweep(path, plan, out_dir, metric, client, scheduler, workers, progress, connect_timeout,
                             timeout)
    finally:
        lock.close()


def _locked_sweep(path, plan, out_dir, metric, client, scheduler, workers, progress, connect_timeout,
                  timeout) -> SweepResult:
    known = read_journal(out_dir)
    rows: dict[str, dict] = {}
    for run in plan.runs:
        earlier = known.get(run.key)
        if earlier is not None and earlier.get("status") == "ok":
            rows[run.key] = {**run.head, **{k: v for k, v in earlier.items() if k not in run.head}}
    reused = len(rows)
    pending = [run for run in plan.runs if run.key not in rows]
    began = clock.perf_counter()
    worker_count = 0
    bar = SweepProgress(len(plan.runs), enabled=progress)
    executed = 0
    if pending:
        cluster = Cluster(client, scheduler, workers, connect_timeout)
        journal = Journal(out_dir)
        try:
            executed, worker_count = _execute(cluster, path, plan, pending, rows, journal, bar, reused,
                                              connect_timeout, timeout)
        finally:
            journal.close()
            bar.close()
            cluster.close()
            written = _finish(plan, rows, known, out_dir)
    else:
        bar.start(reused)
        bar.close()
        written = _finish(plan, rows, known, out_dir)
    files = {"csv": out_dir / CSV_FILE, "parquet": out_dir / PARQUET_FILE, "journal": out_dir / JOURNAL}
    heatmap = write_heatmap(plan, rows, metric, out_dir / f"heatmap_{metric}.png")
    if heatmap is not None:
        files["heatmap"] = heatmap
    failed_total = int(sum(1 for row in rows.values() if row.get("status") != "ok"))
    return SweepResult(written, len(plan.runs), executed, reused, failed_total, clock.perf_counter() - began,
                       worker_count, files, plan.duplicates)


def _execute(cluster: Cluster, path: Path, plan: Plan, pending: list[Run], rows: dict, journal: Journal,
             bar: SweepProgress, reused: int, connect_timeout: float, run_timeout: float) -> tuple[int, int]:
    """Submit the pending runs, journal each row as it arrives; (runs done, workers)."""
    client = cluster.client
    try:
        client.wait_for_workers(1, timeout=connect_timeout)
    except Exception as error:
        raise SweepError(f"no Dask worker joined within {connect_timeout:g} s ({one_line(error)})") from None
    worker_count = len(client.nthreads())
    plugin_name, system = _share_system(cluster, path)
    futures = {}
    tag = uuid.uuid4().hex[:8]
    for run in pending:
        task = run.task(plan.stop_time, plan.step_size, plan.algorithm, plan.parameter_set)
        task.update(system)
        future = client.submit(run_point, task, key=f"tora-sweep-{run.key}-{tag}", pure=False, retries=0)
        futures[future] = run
    executed = failed = 0
    bar.start(reused)
    try:
        for future, result in _results(client, futures, run_timeout, connect_timeout):
            run = futures.pop(future)
            row = {**run.head, **result}
            rows[run.key] = row
            journal.append(row)
            executed += 1
            failed += row["status"] != "ok"
            bar.update(reused + executed, failed)
            future.release()
    finally:
        for future in futures:
            future.cancel()
        if plugin_name is not None:
            try:
                client.unregister_worker_plugin(plugin_name)
            except Exception:  # the cluster is going away anyway
                pass
    return executed, worker_count


def _failed_row(status: str) -> dict:
    return {"status": f"failed: {status}", "wall_time": float("nan"), "sim_wall_time": float("nan"), "worker": ""}


def _results(client, futures: dict, timeout: float, connect_timeout: float):
    """(future, result columns) as the runs finish; a run that has executed longer
    than ``timeout`` s on its worker (the workers' own task start times) is given up:
    a ``failed: timeout`` row, its worker process ended (a hung FMU cannot be stopped
    otherwise; a nanny starts a new one).  Runs still waiting when no worker has been
    connected for ``connect_timeout`` s fail too."""
    from dask.distributed import wait

    waiting = dict(futures)
    by_key = {future.key: future for future in waiting}
    lonely = None  # since when no worker is connected
    poll = min(1.0, timeout / 4)
    while waiting:
        try:
            done, _ = wait(list(waiting), timeout=poll, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        for future in done:
            waiting.pop(future)
            try:
                yield future, future.result()
            except Exception as error:  # the worker died, the task could not be unpickled, ...
                yield future, _failed_row(one_line(error))
        if done:
            continue
        try:
            executing = client.run(executing_seconds)
        except Exception:  # a worker going away: look again at the next poll
            continue
        for worker, seconds in executing.items():
            for key, elapsed in seconds.items():
                future = by_key.get(key)
                if future in waiting and elapsed > timeout:
                    waiting.pop(future)
                    future.cancel()
                    yield future, {**_failed_row(f"timeout (still running after {timeout:g} s)"), "worker": worker}
                    try:  # its nanny starts a fresh one (a graceful restart would wait for the hung task)
                        client.run(exit_at_once, workers=[worker], wait=False)
                    except Exception:  # already gone
                        pass
        if not client.nthreads():
            lonely = lonely if lonely is not None else clock.monotonic()
            if clock.monotonic() - lonely > connect_timeout:
                for future in list(waiting):
                    waiting.pop(future)
                    future.cancel()
                    yield future, _failed_row(f"no worker left for {connect_timeout:g} s")
        else:
            lonely = None


def _share_system(cluster: Cluster, path: Path) -> tuple[str | None, dict[str, str]]:
    """Give every worker, present and future, this sweep's copy of the system file (a
    file rebuilt while the sweep runs does not change its runs); returns the worker
    plugin to unregister afterwards (or None) and what the tasks need to find the copy.

    A local cluster's workers read the copy from its scratch folder.  Other workers
    get the bytes: a Dask UploadFile worker plugin writes them into each worker's
    local directory, also on workers that join or restart later."""
    data = path.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    name = system_file_name(digest)
    if cluster.shared_folder is not None:
        copy = cluster.shared_folder / name
        copy.write_bytes(data)
        return None, {"system_path": str(copy)}
    from distributed.diagnostics.plugin import UploadFile

    with tempfile.TemporaryDirectory(prefix="tora-sweep-") as folder:
        copy = Path(folder) / name
        copy.write_bytes(data)
        plugin = UploadFile(str(copy), load=False)
    plugin_name = f"tora-sweep-system-{digest[:16]}"
    cluster.client.register_plugin(plugin, name=plugin_name)
    return plugin_name, {"system_file": name}


def _finish(plan: Plan, rows: Mapping[str, dict], known: Mapping[str, dict], out_dir: Path) -> Table:
    """Tables of this sweep (plan order) and the journal compacted to one row per key;
    returns the table."""
    written = Table([rows[run.key] for run in plan.runs if run.key in rows], plan.columns)
    write_tables(written, out_dir)
    merged = dict(known)
    merged.update(rows)
    compact_journal(out_dir, merged)
    return written
