"""``tora-cosim sweep``: many full co-simulations over a grid or a random sample, on Dask.

Every run is one :func:`orchestrator.tora.api.simulate` of the system file (all FMUs, the
master, the default or given stop time, step and coupling) in a Dask worker process,
measured with :func:`orchestrator.tora.metrics.axis_metrics` on the run's cycle table
(``adaptive_steps=None``: each run is judged on its own adaptive cycles), exactly as a
single ``tora-cosim run`` of the same parameters would be.  Only the metrics row goes
back to the client, never the DataFrame.

* **Points.** ``--grid NAME=START:STOP:COUNT`` (COUNT evenly spaced values, both ends
  included) or ``--grid NAME=V1,V2,...``; repeated ``--grid`` options form the full
  factorial (the last one varies fastest).  ``--samples N --seed S`` draws N points with
  ``--uniform NAME=LOW:HIGH`` (the value) and ``--factor NAME=LOW:HIGH`` (a factor on
  the parameter's default: the SSP's start value if it binds one, else the FMU's model
  description start value), each uniform in [LOW, HIGH]; with a grid as well, every
  grid point is run with the same N samples.  ``--set`` fixes a parameter for all runs;
  ``--modes adaptive,non_adaptive`` runs every point once per mode
  (``controller.adaptive`` true/false).  Values are typed by the FMU variable
  (Real, Integer, Boolean, String) before anything runs, so ``2`` and ``2.0`` are the
  same run of a Real (an Integer is an integer literal: ``2.0`` is refused, see
  :mod:`orchestrator.literals`) and an unknown name or a malformed value is a usage
  error, not a failed run.
* **Key.** A run is identified by the first 16 hex digits of the SHA-256 of the
  canonical JSON of its typed parameter values (sorted by name, fixed ones included),
  its mode, stop time, step size, algorithm and parameter set.
* **The system file** is read once by the client, which gives the workers a copy of
  it (named by its SHA-256; rebuilding the file during a sweep does not change its
  runs).  The workers of a local cluster read the copy from the sweep's scratch folder.
  Workers of a given scheduler get its bytes in a Dask ``UploadFile`` worker plugin,
  which writes it once into each worker's local directory, also on workers that join
  or restart later; a remote worker needs no shared file system.  Tasks carry only
  the copy's name and their parameters.  Workers need tora-cosim installed (the task
  function is imported there); the FMUs come inside the system file.
* **Resume.** Every finished run is appended at once to ``runs.jsonl`` in the output
  folder.  A new sweep into the same folder reuses every row of the journal whose key it
  plans and whose status is ``ok``; failed and missing runs are (re)done.  Rows of other
  sweeps stay in the journal (compacted to the last row per key), the tables hold this
  sweep's runs only.  Without a journal, a ``sweep.parquet`` there is read instead.
* **Output.** ``sweep.csv`` and ``sweep.parquet`` (one row per run, in plan order;
  :class:`SweepResult` holds the same table, as ``rows`` and as a DataFrame ``frame``), and
  for a 2-D grid (exactly two ``--grid`` axes with more than one value, no random
  sample) ``heatmap_<metric>.png`` with one panel per mode.  The default metric,
  ``mean_max_slot_end_error``, is the mean over q1, q2, q3 of each axis's largest
  |qN_i - q_i| at the end of its slots (rad, rad and m added as numbers; NaN when an
  axis had no slot, i.e. for stop times below 4 s).

A failed run (a value the FMU refuses, a step that fails, a worker that dies) becomes a
row with ``status = "failed: <one line>"`` and NaN metrics; it never stops the sweep.

* **Size.** The plan is checked whole but each run is made from its index when it is
  submitted, at most a few per worker thread at a time: memory follows the runs in
  flight and the rows finished, not the size of the grid.  ``--workers`` is refused
  above what the machine can run (:func:`.cluster.worker_limit`).  A stop (SIGINT,
  SIGTERM, SIGHUP) kills the local workers, writes no tables and removes stale ones;
  the journal holds every finished row.

The package: :mod:`.spec` (options, parsing, columns), :mod:`.plan` (runs and keys),
:mod:`.worker` (one run), :mod:`.journal` (resume), :mod:`.tables`, :mod:`.heatmap`,
:mod:`.progress`, :mod:`.cluster` (Dask), :mod:`.runner` (the sweep), :mod:`.command`
(the subcommand).
"""

from .plan import Plan, Run, SystemInfo, plan_runs, run_key
from .runner import SweepResult, sweep
from .spec import AXIS_METRICS, DEFAULT_METRIC, SweepError, SweepSpec, metric_columns, parse_values
from .worker import run_metrics, run_point

__all__ = [
    "AXIS_METRICS",
    "DEFAULT_METRIC",
    "Plan",
    "Run",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "SystemInfo",
    "metric_columns",
    "parse_values",
    "plan_runs",
    "run_key",
    "run_metrics",
    "run_point",
    "sweep",
]
