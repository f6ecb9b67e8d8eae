"""``tora-cosim sweep``: its arguments, and the summary it prints."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ...literals import integer_option, real_option
from ...protocol import ALGORITHMS
from ...session import parse_assignment
from .heatmap import label
from .runner import SweepResult, sweep
from .spec import (
    DEFAULT_METRIC,
    DEFAULT_OUT,
    DEFAULT_RUN_TIMEOUT,
    TIMING_COLUMNS,
    SweepError,
    SweepSpec,
    metric_columns,
    parse_range,
    split_assignment,
)

__all__ = ["add_subcommand", "command", "summary"]


EXAMPLES = """\
examples:
  tora-cosim sweep --grid controller.Ac1=-2:-0.25:8 --grid controller.Lambda=2:6:5 --stop-time 30
  tora-cosim sweep --grid controller.adaptive=true,false --grid plant.m=1.5:2.5:5
  tora-cosim sweep --samples 100 --seed 1 --factor controller.M_a=0.5:2 --factor controller.m_a=0.5:2 \\
      --modes adaptive,non_adaptive --out results/monte_carlo
  tora-cosim sweep --grid controller.Ac2=-3:-1:5 --scheduler tcp://127.0.0.1:8786

Rows: the parameters, mode, stop_time, step_size, algorithm, then per axis
q{1,2,3}_{rms_own_slots, rms_whole_run, max_slot_end_error, acceleration_rms,
acceleration_median_abs, slots, adaptive_cycles} (orchestrator.metrics.axis_metrics of the
run alone), mean_* over the axes, wall_time, sim_wall_time, worker, status.
Rerunning with the same --out redoes only runs that are missing or failed; one sweep at
a time writes an --out folder (a second one is refused).
Exit status: 0 if every run is ok, 1 if any failed (the tables are written anyway), 2 bad
input, 130 interrupted (Ctrl-C, SIGTERM, SIGHUP).
"""


def add_subcommand(sub) -> None:
    """The 'sweep' subcommand (registered by orchestrator.cli)."""
    p = sub.add_parser(
        "sweep",
        help="many co-simulations over a grid or random sample of parameters, on Dask",
        description="Run the system once per point of a grid or random sample, on Dask worker processes, "
                    "and tabulate each run's tracking metrics.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--system", type=Path, help="SSP file, or 'native' for the all-native ToraClosedLoopNative.ssp (default: ToraClosedLoop.ssp; both built on first use in the user cache)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=START:STOP:COUNT|NAME=V1,V2,...",
                   help="grid axis: COUNT evenly spaced values, ends included, or a comma list (repeat for a "
                        "full factorial)")
    p.add_argument("--samples", type=integer_option("--samples"), default=None, metavar="N",
                   help="number of random points")
    p.add_argument("--seed", type=integer_option("--seed"), default=0, help="seed of the random points (default: 0)")
    p.add_argument("--uniform", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="draw the value uniformly in [LOW, HIGH] (repeatable; needs --samples)")
    p.add_argument("--factor", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="draw a factor uniformly in [LOW, HIGH] on the parameter's default start value "
                        "(repeatable; needs --samples)")
    p.add_argument("--set", dest="assignments", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="fix a parameter for all runs (repeatable)")
    p.add_argument("--modes", default=None, metavar="adaptive,non_adaptive",
                   help="run every point in these modes (controller.adaptive true/false; default: no override)")
    p.add_argument("--stop-time", type=real_option("--stop-time"), default=None,
                   help="stop time in s (default: the SSP's, else 30)")
    p.add_argument("--step-size", type=real_option("--step-size"), default=None,
                   help="communication step in s (default: the SSP's, else 0.001)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel", help="coupling (default: gauss-seidel)")
    p.add_argument("--parameter-set", help="apply a named parameter set of the SSP to every run")
    p.add_argument("--workers", type=integer_option("--workers"), default=None,
                   help="local worker processes, one thread each (default: one per core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this Dask scheduler instead of a local cluster")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: results/sweep/)")
    p.add_argument("--timeout", type=real_option("--timeout"), default=DEFAULT_RUN_TIMEOUT, metavar="SECONDS",
                   help=f"a run still executing after this long is a 'failed: timeout' row and its worker is "
                        f"restarted (default: {DEFAULT_RUN_TIMEOUT:g})")
    p.add_argument("--metric", default=DEFAULT_METRIC,
                   help=f"column drawn in the heatmap of a 2-D grid (default: {DEFAULT_METRIC}, the mean over "
                        "q1..q3 of each axis's largest |qN_i - q_i| at its slot ends)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    # Garbage collection stays off until the cluster starts (orchestrator.startup_gc).
    p.set_defaults(handler=command, resumes_collection=True)


def command(args) -> int:
    if args.scheduler and args.workers is not None:
        raise SweepError("--workers and --scheduler exclude each other (workers of a scheduler are its own)")
    grid = [split_assignment(text, "--grid") for text in args.grid]
    uniform = [parse_range(text, "--uniform") for text in args.uniform]
    factor = [parse_range(text, "--factor") for text in args.factor]
    fixed = dict(parse_assignment(text) for text in args.assignments)
    spec = SweepSpec(grid=grid, uniform=uniform, factor=factor, samples=args.samples, seed=args.seed, fixed=fixed,
                     modes=args.modes, stop_time=args.stop_time, step_size=args.step_size, algorithm=args.algorithm,
                     parameter_set=args.parameter_set)
    result = sweep(args.system, spec, out=args.out, metric=args.metric, scheduler=args.scheduler,
                   workers=args.workers, progress=not args.no_progress, timeout=args.timeout)
    print(summary(result, args.metric))
    return 0 if result.failed == 0 else 1


def summary(result: SweepResult, metric: str = DEFAULT_METRIC) -> str:
    """A few lines: counts, the best run by the metric, the files."""
    rows = result.rows
    lines = [
        f"sweep       {result.planned} runs ({result.executed} new"
        + (f" on {result.workers} worker(s)" if result.executed else "")
        + f", {result.reused} reused from an earlier sweep), {result.failed} failed, {result.wall_time:.1f} s"
    ]
    if result.duplicates:
        lines.append(f"            {result.duplicates} duplicate point(s) run once")
    scored = [(float(row[metric]), index) for index, row in enumerate(rows)
              if row.get("status") == "ok" and row.get(metric) is not None and not math.isnan(float(row[metric]))]
    if scored:
        best = rows[min(scored)[1]]  # the first of equal values
        skip = {"key", "stop_time", "step_size", "algorithm", "parameter_set", *metric_columns(), *TIMING_COLUMNS}
        described = ", ".join(f"{name}={label(best.get(name))}" for name in result.table.columns if name not in skip)
        lines.append(f"lowest      {metric} = {float(best[metric]):.4g} ({described})")
    for row in [row for row in rows if row.get("status") != "ok"][:3]:
        lines.append(f"failed      {row['key']}: {str(row['status'])[len('failed: '):]}")
    lines.append("written     " + ", ".join(str(p) for name, p in result.files.items() if name != "journal"))
    return "\n".join(lines)
