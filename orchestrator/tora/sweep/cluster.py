"""The Dask cluster of a sweep: a client on a given scheduler, or a LocalCluster on
loopback started and stopped here.

The local workers are forked from this process rather than spawned (Dask's default):
a spawned worker imports Python, Dask, numpy and tora-cosim afresh and its nanny takes
about a second to stop again, which on a short sweep costs more than the runs gain
from the second core.  A forked worker starts with all of that imported.  Nothing in
the client holds an FMU open while the cluster starts (it reads model descriptions
only), so the forked workers load their FMUs themselves, as spawned ones would.

Workers forked from a process in which a sweep had already run used to hang in their
first worker-plugin call (distributed 2026.11); a local cluster's workers get no plugin
since they read the system file from the sweep's scratch folder (see runner's
``_share_system``), and every local cluster forks (tests/integration/test_sweep.py runs several
sweeps in one process).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import shutil
import signal
import threading
from pathlib import Path

from ... import startup_gc
from ...tempfolders import make_temp_folder
from .spec import SweepError
from .worker import SCRATCH_VARIABLE, one_line

__all__ = ["Cluster", "START_METHOD", "check_scheduler", "check_workers", "usable_cores", "worker_limit"]

#: How a local cluster starts its worker processes (see the module docstring).
START_METHOD = "fork"
#: A local cluster's periodic checks, made less frequent: its event-loop tick (20 ms by
#: default, only for "event loop unresponsive" warnings), the system monitor (500 ms,
#: for the dashboard) and the nannies' memory check (100 ms; a worker over its memory
#: limit is still restarted, up to 2 s later).  Together they took half of this
#: process's CPU time while the runs go (0.145 -> 0.069 s over 8 runs of 30 s on 2
#: workers), and on 2 cores that time is taken from the runs.
QUIETER_MONITORS = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "2s",
}


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), else all of the machine's."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def available_memory() -> int | None:
    """Bytes of memory available to new processes (MemAvailable of /proc/meminfo, else
    the free pages), None if the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return None


#: Local worker processes allowed per usable core: the runs are single-threaded and
#: CPU-bound, so more than one per core gains nothing; a few are allowed for
#: experiments, far more only cost memory and start-up time.
WORKERS_PER_CORE = 4
#: What one local worker process may take (a forked worker running a run, with room).
WORKER_MEMORY = 400 * 2**20


def worker_limit() -> tuple[int, str]:
    """The most local workers this machine can run, and why (for the refusal)."""
    cores = usable_cores()
    limit, reason = WORKERS_PER_CORE * cores, f"{cores} usable core(s) x {WORKERS_PER_CORE}"
    memory = available_memory()
    if memory is not None and memory // WORKER_MEMORY < limit:
        limit = max(1, memory // WORKER_MEMORY)
        reason = f"{memory / 2**30:.1f} GiB of available memory at {WORKER_MEMORY // 2**20} MiB per worker"
    return limit, reason


def check_workers(count: int | None) -> int:
    """The number of local workers to start: ``count`` if this machine can run that
    many (else a one-line refusal), by default one per usable core (fewer if memory
    is short)."""
    limit, reason = worker_limit()
    if count is None:
        return max(1, min(usable_cores(), limit))
    if isinstance(count, bool) or not isinstance(count, int):
        raise SweepError(f"--workers {count!r}: expected a whole number")
    if count < 1:
        raise SweepError("--workers must be at least 1")
    if count > limit:
        raise SweepError(f"--workers {count}: this machine runs at most {limit} local worker process(es) "
                         f"({reason}); give --workers {limit} or fewer")
    return count


#: Schemes of Dask addresses made of a host and a port.
HOST_PORT_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def check_scheduler(address: str) -> str:
    """``address`` if it is a Dask scheduler address (tcp://HOST:PORT and its kin),
    else a one-line refusal naming what is wrong."""
    from distributed.comm.addressing import get_address_host_port, parse_address

    def refuse(why: str) -> SweepError:
        return SweepError(f"--scheduler {address!r}: {why}; expected tcp://HOST:PORT")

    if not isinstance(address, str) or not address.strip():
        raise refuse("no address")
    try:
        scheme, _ = parse_address(address)
    except (TypeError, ValueError) as error:
        raise refuse(one_line(error)) from None
    if scheme not in HOST_PORT_SCHEMES:
        raise refuse(f"unknown scheme {scheme!r} (Dask's are {', '.join(HOST_PORT_SCHEMES)})")
    try:
        host, port = get_address_host_port(address)
    except (TypeError, ValueError) as error:
        text = str(error)
        raise refuse("the port is not a number" if "invalid literal for int()" in text else text) from None
    if not host:
        raise refuse("no host")
    if not 1 <= port <= 65535:
        raise refuse(f"port {port} is outside 1-65535")
    return address


def _import_what_runs_need() -> None:
    """Import here, before the workers are forked, what every run imports on its first
    call and the client has not imported yet (fmpy's FMI 2.0 layer, the C stepping
    kernel, built here if it is not cached yet): the workers then start with it instead
    of each loading it on the critical path.  Runs and the client's tables need no
    pandas (see :mod:`.tables`), so it is not imported at all."""
    import fmpy.fmi2  # noqa: F401

    from ...stepper import library

    library()


class _StopFilter(logging.Filter):
    """Keeps the event loop's tracebacks of a stopped sweep off the terminal: once
    :attr:`stopping` is set, everything (nannies whose worker was killed while it
    started, "Nanny failed to start"); before, a Dask defect (distributed 2026.11): a
    Ctrl-C or SIGTERM that reaches ``distributed.utils.sync`` before its coroutine
    has started makes the ``cancel`` callback it schedules fail with a NameError,
    which tornado logs with its traceback; the stop itself is unaffected."""

    stopping = False

    def filter(self, record: logging.LogRecord) -> bool:
        if self.stopping:
            return False
        error = record.exc_info[1] if record.exc_info else None
        if not isinstance(error, NameError) or error.__traceback__ is None:
            return True
        frame = error.__traceback__
        while frame.tb_next is not None:
            frame = frame.tb_next
        code = frame.tb_frame.f_code
        return not (code.co_name == "cancel" and Path(code.co_filename).match("distributed/utils.py"))


#: The name Dask's nannies give their worker processes.
WORKER_PROCESS_NAME = "Dask Worker process"
#: The loggers of failed event-loop callbacks (tornado's, asyncio's).
LOOP_LOGGERS = ("tornado.application", "asyncio")


class Cluster:
    """A Client on an existing scheduler, or on a LocalCluster started (and stopped) here.

    A local cluster is started empty and then scaled to its workers, so that an
    interruption while they start finds them all, and :meth:`close` with ``quick``
    (an interrupted sweep) kills the worker processes at once instead of asking
    each to finish: a stop takes about a second and prints nothing, with any number
    of workers."""

    def __init__(self, client=None, scheduler: str | None = None, workers: int | None = None,
                 timeout: float = 30.0) -> None:
        self.client, self.cluster, self.owned = client, None, client is None
        #: A folder on the workers' own disk (a local cluster's), else None.
        self.shared_folder: Path | None = None
        self._filter = _StopFilter()
        for name in LOOP_LOGGERS:
            logging.getLogger(name).addFilter(self._filter)
        if client is None:
            try:
                self._open(scheduler, workers, timeout)
            except BaseException:
                self.close(quick=True)
                raise

    def _open(self, scheduler: str | None, workers: int | None, timeout: float) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SweepError("the sweep needs Dask: pip install 'tora-cosim[sweep]'") from None
        if scheduler:
            check_scheduler(scheduler)
        else:
            count = check_workers(workers)
            _import_what_runs_need()
        startup_gc.resume()  # the imports are done; forked workers start with them frozen
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{timeout}s")
            except (OSError, TimeoutError, ValueError) as error:
                raise SweepError(f"--scheduler {scheduler}: cannot connect ({one_line(error)})") from None
            return
        self._quiet()
        # The workers' temporary files (extracted FMUs) and Dask's scratch space go
        # to a folder of this sweep, removed on close: a worker that is killed (a
        # timeout, SIGTERM) cannot clean up itself, and Dask keeps its scratch space.
        self._scratch = str(make_temp_folder("tora-sweep-workers-"))  # stamped: swept up if the sweep is killed
        self.shared_folder = Path(self._scratch)
        self._start_local(LocalCluster, Client, count, timeout)

    def _start_local(self, local_cluster, client, count: int, timeout: float) -> None:
        import dask

        # Held until close: workers still starting when a sweep is stopped must fork too.
        self._config = dask.config.set({"temporary-directory": self._scratch,  # the scheduler's too
                                        "distributed.worker.multiprocessing-method": START_METHOD,
                                        **QUIETER_MONITORS})
        self._children_before = {child.pid for child in multiprocessing.active_children()}
        self.cluster = local_cluster(
            env={"TMPDIR": self._scratch, SCRATCH_VARIABLE: self._scratch},
            local_directory=self._scratch,
            n_workers=0,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",  # no fixed port (without bokeh only /health etc.)
            # Worker failures become rows; their logs (tracebacks of a worker losing its
            # scheduler while an interrupted sweep shuts down) only with --debug.
            silence_logs=logging.ERROR if logging.getLogger().isEnabledFor(logging.DEBUG) else logging.CRITICAL,
        )
        self.client = client(self.cluster, timeout=f"{timeout}s")
        self.cluster.scale(count)
        self.client.wait_for_workers(count, timeout=timeout)

    def _quiet(self) -> None:
        """Keep the local scheduler's and nannies' INFO lines out of a CLI at WARNING
        (they propagate to the root handler); restored on close."""
        logger = logging.getLogger("distributed")
        self._old_level = logger.level
        if not logging.getLogger().isEnabledFor(logging.INFO):
            logger.setLevel(logging.WARNING)

    def _kill_local_workers(self) -> None:
        """End every local worker process now (SIGKILL) and keep the nannies from
        starting new ones: what a stopped sweep's workers were running is discarded
        anyway, and a graceful close waits for every run and nanny in turn.  Worker
        processes no nanny knows yet (still starting) are found among this process's
        children started since the cluster was made."""
        nannies = list(getattr(self.cluster, "workers", {}).values()) if self.cluster is not None else []
        for nanny in nannies:
            try:
                nanny.close_gracefully(reason="sweep-stopped")  # no restart of a worker that exits
            except Exception:  # pragma: no cover - a nanny that never started
                pass
        pids = {getattr(nanny, "pid", None) for nanny in nannies}
        before = getattr(self, "_children_before", None)
        if before is not None:
            pids |= {child.pid for child in multiprocessing.active_children()
                     if child.pid not in before and child.name.startswith(WORKER_PROCESS_NAME)}
        for pid in pids - {None}:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:  # gone already
                pass

    def _unfilter(self) -> None:
        for name in LOOP_LOGGERS:
            logging.getLogger(name).removeFilter(self._filter)

    def close(self, quick: bool = False) -> None:
        """Close the client and a local cluster and remove the scratch folder; ``quick``
        (a stopped sweep): kill the local workers first (and again after the close, for
        any that were still starting), with Dask's messages about their loss silenced,
        short timeouts, and further stop signals held until the folder is gone."""
        if not self.owned:
            self._unfilter()
            return
        held = _hold_stop_signals() if quick else {}
        try:
            if quick:
                self._filter.stopping = True
                logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)
                self._kill_local_workers()
            for part, seconds in ((self.client, 2), (self.cluster, 3)):
                if part is None:
                    continue
                try:
                    part.close(**({"timeout": seconds} if quick else {}))
                except Exception:
                    if not quick:
                        raise
            if quick:
                self._kill_local_workers()
        finally:
            if getattr(self, "_config", None) is not None:
                self._config.__exit__(None, None, None)
                self._config = None
            if getattr(self, "_scratch", None):
                shutil.rmtree(self._scratch, ignore_errors=True)
                self._scratch = None
            if hasattr(self, "_old_level"):
                logging.getLogger("distributed").setLevel(self._old_level)
            self._unfilter()
            for number, handler in held.items():
                signal.signal(number, handler)


def _hold_stop_signals() -> dict:
    """Ignore SIGINT, SIGTERM and SIGHUP while a stopped sweep cleans up (the main
    thread only); returns the handlers to put back."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {number: signal.signal(number, signal.SIG_IGN) for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
