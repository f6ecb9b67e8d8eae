"""The Dask cluster of a sweep: a client on a given scheduler, or a LocalCluster on
loopback started and stopped here.

The local workers are forked from this process rather than spawned (Dask's default):
a spawned worker imports Python, Dask, numpy and tora-cosim afresh and its nanny takes
about a second to stop again, which on a short sweep costs more than the runs gain
from the second core.  A forked worker starts with all of that imported.  Nothing in
the client holds an FMU open while the cluster starts (it reads model descriptions
only), so the forked workers load their FMUs themselves, as spawned ones would.

Only a process's first local cluster is forked: workers forked from a process in which
a sweep has already run hang in their first plugin call (seen with distributed
2026.11, whatever the first cluster's start method; two bare clusters in a row fork
fine, so it is state a sweep leaves behind, not yet pinned down).  Later clusters are
spawned, which is slower to start but always works; the command line runs one sweep
per process, so it always forks.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile

from .spec import SweepError
from .worker import SCRATCH_VARIABLE, one_line

__all__ = ["Cluster", "START_METHOD"]

#: How a process's first local cluster starts its workers (see the module docstring).
START_METHOD = "fork"
#: How later ones do.
LATER_START_METHOD = "spawn"
_local_clusters = 0


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _import_what_runs_need() -> None:
    """Import here, before the workers are forked, what every run imports on its first
    call (fmpy, pandas): the workers then start with it instead of each importing it
    on the critical path, and the client needs pandas for the tables anyway."""
    import fmpy.fmi2  # noqa: F401
    import pandas  # noqa: F401


class Cluster:
    """A Client on an existing scheduler, or on a LocalCluster started (and stopped) here."""

    def __init__(self, client=None, scheduler: str | None = None, workers: int | None = None,
                 timeout: float = 30.0) -> None:
        self.client, self.cluster, self.owned = client, None, client is None
        if client is not None:
            return
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SweepError("the sweep needs Dask: pip install 'tora-cosim[sweep]'") from None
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
            self._scratch = tempfile.mkdtemp(prefix="tora-sweep-workers-")
            import dask

            self._config = dask.config.set({"temporary-directory": self._scratch})  # the scheduler's too
            global _local_clusters
            method = START_METHOD if _local_clusters == 0 else LATER_START_METHOD
            _local_clusters += 1
            if method == "fork":
                _import_what_runs_need()
            with dask.config.set({"distributed.worker.multiprocessing-method": method}):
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
