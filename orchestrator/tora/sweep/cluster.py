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
``_share_system``), and every local cluster forks (tests/test_sweep.py runs several
sweeps in one process).
"""

from __future__ import annotations

import logging
import os
import shutil
from pathlib import Path

from ... import collection
from ...tempfolders import make_temp_folder
from .spec import SweepError
from .worker import SCRATCH_VARIABLE, one_line

__all__ = ["Cluster", "START_METHOD"]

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


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _import_what_runs_need() -> None:
    """Import here, before the workers are forked, what every run imports on its first
    call and the client has not imported yet (fmpy's FMI 2.0 layer, the C stepping
    kernel, built here if it is not cached yet): the workers then start with it instead
    of each loading it on the critical path.  Runs and the client's tables need no
    pandas (see :mod:`.tables`), so it is not imported at all."""
    import fmpy.fmi2  # noqa: F401

    from ...stepper import library

    library()


class Cluster:
    """A Client on an existing scheduler, or on a LocalCluster started (and stopped) here."""

    def __init__(self, client=None, scheduler: str | None = None, workers: int | None = None,
                 timeout: float = 30.0) -> None:
        self.client, self.cluster, self.owned = client, None, client is None
        #: A folder on the workers' own disk (a local cluster's), else None.
        self.shared_folder: Path | None = None
        if client is not None:
            return
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SweepError("the sweep needs Dask: pip install 'tora-cosim[sweep]'") from None
        if not scheduler:
            _import_what_runs_need()
        collection.resume()  # the imports are done; forked workers start with them frozen
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{timeout}s")
            except (OSError, TimeoutError) as error:
                raise SweepError(f"--scheduler {scheduler}: cannot connect ({one_line(error)})") from None
        else:
            count = workers if workers is not None else _default_workers()
            if count < 1:
                raise SweepError("--workers must be at least 1")
            self._quiet()
            # The workers' temporary files (extracted FMUs) and Dask's scratch space go
            # to a folder of this sweep, removed on close: a worker that is killed (a
            # timeout, SIGTERM) cannot clean up itself, and Dask keeps its scratch space.
            self._scratch = str(make_temp_folder("tora-sweep-workers-"))  # stamped: swept up if the sweep is killed
            self.shared_folder = Path(self._scratch)
            import dask

            self._config = dask.config.set({"temporary-directory": self._scratch})  # the scheduler's too
            with dask.config.set({"distributed.worker.multiprocessing-method": START_METHOD, **QUIETER_MONITORS}):
                self.cluster = LocalCluster(
                    env={"TMPDIR": self._scratch, SCRATCH_VARIABLE: self._scratch},
                    local_directory=self._scratch,
                    n_workers=count,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",  # no fixed port (without bokeh only /health etc.)
                    # Worker failures become rows; their logs (tracebacks of a worker losing its
                    # scheduler while an interrupted sweep shuts down) only with --debug.
                    silence_logs=logging.ERROR if logging.getLogger().isEnabledFor(logging.DEBUG) else logging.CRITICAL,
                )
            self.client = Client(self.cluster, timeout=f"{timeout}s")

    def _quiet(self) -> None:
        """Keep the local scheduler's and nannies' INFO lines out of a CLI at WARNING
        (they propagate to the root handler); restored on close."""
        logger = logging.getLogger("distributed")
        self._old_level = logger.level
        if not logging.getLogger().isEnabledFor(logging.INFO):
            logger.setLevel(logging.WARNING)

    def close(self) -> None:
        if not self.owned:
            return
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            if getattr(self, "_config", None) is not None:
                self._config.__exit__(None, None, None)
            if getattr(self, "_scratch", None):
                shutil.rmtree(self._scratch, ignore_errors=True)
            if hasattr(self, "_old_level"):
                logging.getLogger("distributed").setLevel(self._old_level)
