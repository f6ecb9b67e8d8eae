"""Run a sweep: plan, resume from the journal, execute on Dask, write the tables."""

from __future__ import annotations

import hashlib
import math
import tempfile
import time as clock
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Collection, Iterator, Mapping

from ...csvfile import LockedFile
from ..system import resolve_system
from .cluster import Cluster, check_scheduler, check_workers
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
    default: one per core; more than this machine can run is refused, see
    :func:`.cluster.check_workers`) is used and closed again.  A run that executes longer
    than ``timeout`` seconds becomes a ``failed: timeout`` row and its worker is
    restarted.  The output folder is locked while the sweep writes it.
    """
    if not (math.isfinite(timeout) and timeout > 0):
        raise SweepError(f"--timeout {timeout!r}: expected a positive number of seconds")
    if metric not in numeric_columns():
        raise SweepError(f"--metric {metric!r}: choose one of {', '.join(numeric_columns())}")
    if client is None and scheduler is not None:
        check_scheduler(scheduler)
    elif client is None:
        check_workers(workers)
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
    finished = {key for key, row in read_journal(out_dir).items() if row.get("status") == "ok"}
    # plan index -> key of this sweep's runs with a row in the journal (reused or run here):
    # the rows themselves are read back for the tables at the end, not held meanwhile.
    done: dict[int, str] = {}
    pending = _Pending(plan, finished, done)
    began = clock.perf_counter()
    worker_count = 0
    bar = SweepProgress(len(plan), enabled=progress)
    executed = 0
    first = pending.next()
    if first is not None:
        pending.hold(first)
        cluster = Cluster(client, scheduler, workers, connect_timeout)
        journal = Journal(out_dir)
        stopped, interrupted = True, False
        try:
            executed, worker_count = _execute(cluster, path, plan, pending, done, journal, bar, connect_timeout,
                                              timeout)
            stopped = False
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            journal.close()
            bar.close()
            cluster.close(quick=stopped)
            if interrupted:
                _drop_tables(out_dir)
            else:
                written, rows = _finish(plan, done, out_dir)
    else:
        bar.start(pending.reused)
        bar.close()
        written, rows = _finish(plan, done, out_dir)
    files = {"csv": out_dir / CSV_FILE, "parquet": out_dir / PARQUET_FILE, "journal": out_dir / JOURNAL}
    heatmap = write_heatmap(plan, rows, metric, out_dir / f"heatmap_{metric}.png")
    if heatmap is not None:
        files["heatmap"] = heatmap
    failed_total = int(sum(1 for row in rows.values() if row.get("status") != "ok"))
    return SweepResult(written, len(plan), executed, pending.reused, failed_total, clock.perf_counter() - began,
                       worker_count, files, plan.duplicates)


class _Pending:
    """The runs still to do, in plan order, made one at a time; a run whose key the
    journal holds as ``ok`` (``finished``) is entered in ``done`` on the way (resume)
    and counted."""

    def __init__(self, plan: Plan, finished: Collection[str], done: dict[int, str]) -> None:
        self._runs = iter(plan.runs)
        self._finished, self._done = finished, done
        self._held: Run | None = None
        self.reused = 0

    def hold(self, run: Run) -> None:
        """Give ``run`` (just taken) again next time."""
        self._held = run

    def next(self) -> Run | None:
        """The next run to do, None when there is none."""
        if self._held is not None:
            run, self._held = self._held, None
            return run
        for run in self._runs:
            if run.key not in self._finished:
                return run
            self._done[run.index] = run.key
            self.reused += 1
        return None

    def __iter__(self) -> Iterator[Run]:
        return self

    def __next__(self) -> Run:
        run = self.next()
        if run is None:
            raise StopIteration
        return run


#: Runs submitted ahead per worker thread: enough that no worker waits for the client,
#: few enough that the client's memory does not grow with the sweep.
IN_FLIGHT_PER_WORKER = 4


def _execute(cluster: Cluster, path: Path, plan: Plan, pending: _Pending, done: dict[int, str], journal: Journal,
             bar: SweepProgress, connect_timeout: float, run_timeout: float) -> tuple[int, int]:
    """Submit the pending runs a window at a time, journal each row as it arrives;
    (runs done, workers)."""
    client = cluster.client
    try:
        client.wait_for_workers(1, timeout=connect_timeout)
    except Exception as error:
        raise SweepError(f"no Dask worker joined within {connect_timeout:g} s ({one_line(error)})") from None
    worker_count = len(client.nthreads())
    plugin_name, system = _share_system(cluster, path)
    tag = uuid.uuid4().hex[:8]

    def submit(run: Run):
        task = run.task(plan.stop_time, plan.step_size, plan.algorithm, plan.parameter_set)
        task.update(system)
        return client.submit(run_point, task, key=f"tora-sweep-{tag}-{run.index}-{run.key}", pure=False, retries=0)

    executed = failed = 0
    bar.start(len(done))
    flight = _Flight(client, submit, pending, run_timeout, connect_timeout)
    try:
        for run, result in flight.results():
            row = {**run.head, **result}
            done[run.index] = run.key
            journal.append(row)
            executed += 1
            failed += row["status"] != "ok"
            bar.update(len(done), failed, pending.reused)
    finally:
        flight.cancel()
        if plugin_name is not None:
            try:
                client.unregister_worker_plugin(plugin_name)
            except Exception:  # the cluster is going away anyway
                pass
    return executed, worker_count


def _failed_row(status: str) -> dict:
    return {"status": f"failed: {status}", "wall_time": float("nan"), "sim_wall_time": float("nan"), "worker": ""}


class _Flight:
    """The runs on the cluster: at most :data:`IN_FLIGHT_PER_WORKER` per worker thread
    submitted at a time, the next ones as earlier ones finish.

    A run that has executed longer than ``timeout`` s on its worker (the workers' own
    task start times) is given up: a ``failed: timeout`` row, its worker process ended
    (a hung FMU cannot be stopped otherwise; a nanny starts a new one).  Runs still
    waiting when no worker has been connected for ``connect_timeout`` s fail too."""

    def __init__(self, client, submit, pending: Iterator[Run], timeout: float, connect_timeout: float) -> None:
        self.client, self.submit, self.pending = client, submit, pending
        self.timeout, self.connect_timeout = timeout, connect_timeout
        self.waiting: dict = {}  # future -> run
        self.by_key: dict = {}  # future key -> future
        self.window = IN_FLIGHT_PER_WORKER * max(1, sum(client.nthreads().values()))

    def _fill(self) -> None:
        while len(self.waiting) < self.window:
            run = next(self.pending, None)
            if run is None:
                return
            future = self.submit(run)
            self.waiting[future] = run
            self.by_key[future.key] = future

    def _take(self, future):
        self.by_key.pop(future.key, None)
        return self.waiting.pop(future)

    def results(self) -> Iterator[tuple[Run, dict]]:
        """(run, result columns) as the runs finish."""
        from dask.distributed import wait

        lonely = None  # since when no worker is connected
        poll = min(1.0, self.timeout / 4)
        self._fill()
        while self.waiting:
            try:
                done, _ = wait(list(self.waiting), timeout=poll, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for future in done:
                run = self._take(future)
                try:
                    result = future.result()
                except Exception as error:  # the worker died, the task could not be unpickled, ...
                    result = _failed_row(one_line(error))
                future.release()
                yield run, result
            self._fill()
            if done:
                continue
            try:
                threads = self.client.nthreads()
                executing = self.client.run(executing_seconds)
            except Exception:  # a worker going away: look again at the next poll
                continue
            self.window = IN_FLIGHT_PER_WORKER * max(1, sum(threads.values()))
            yield from self._timed_out(executing)
            if not threads:
                lonely = lonely if lonely is not None else clock.monotonic()
                if clock.monotonic() - lonely > self.connect_timeout:
                    yield from self._abandon()
            else:
                lonely = None
            self._fill()

    def _timed_out(self, executing: Mapping[str, Mapping[str, float]]) -> Iterator[tuple[Run, dict]]:
        for worker, seconds in executing.items():
            for key, elapsed in seconds.items():
                future = self.by_key.get(key)
                if future in self.waiting and elapsed > self.timeout:
                    run = self._take(future)
                    future.cancel()
                    yield run, {**_failed_row(f"timeout (still running after {self.timeout:g} s)"), "worker": worker}
                    try:  # its nanny starts a fresh one (a graceful restart would wait for the hung task)
                        self.client.run(exit_at_once, workers=[worker], wait=False)
                    except Exception:  # already gone
                        pass

    def _abandon(self) -> Iterator[tuple[Run, dict]]:
        """No worker is left: the runs submitted fail, the others are not submitted (the
        sweep ends; a rerun into the same folder does them)."""
        status = f"no worker left for {self.connect_timeout:g} s"
        self.pending = iter(())
        for future in list(self.waiting):
            run = self._take(future)
            future.cancel()
            yield run, _failed_row(status)

    def cancel(self) -> None:
        """Cancel what is still on the cluster (an interrupted or failed sweep)."""
        if self.waiting:
            try:
                self.client.cancel(list(self.waiting))
            except Exception:  # the cluster is going away anyway
                pass
            self.waiting.clear()
            self.by_key.clear()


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


def _drop_tables(out_dir: Path) -> None:
    """An interrupted sweep: no tables (writing them costs time in proportion to the rows
    done, and a stop must be quick), and none of an earlier sweep that no longer
    describe the folder; every finished row is in the journal, from which a rerun
    resumes and writes them."""
    for path in [out_dir / CSV_FILE, out_dir / PARQUET_FILE, *out_dir.glob("heatmap_*.png")]:
        path.unlink(missing_ok=True)


def _finish(plan: Plan, done: Mapping[int, str], out_dir: Path) -> tuple[Table, dict[int, dict]]:
    """Tables of this sweep (plan order), its rows read back from the journal, and the
    journal compacted to one row per key; returns the table and the rows by plan index."""
    journal = read_journal(out_dir, quiet=True)  # every row finished here, the last one per key
    rows: dict[int, dict] = {}
    for index in sorted(done):
        earlier = journal.get(done[index])
        if earlier is not None:
            head = plan.run(index).head
            rows[index] = {**head, **{k: v for k, v in earlier.items() if k not in head}}
    written = Table(list(rows.values()), plan.columns)
    write_tables(written, out_dir)
    compact_journal(out_dir, journal)
    return written, rows
