"""How a sweep scales, measured as whole commands: ``tora-cosim sweep`` of the same runs
on 1 and on 2 local Dask workers, and on each system given.

    python benchmarks/sweep_scaling.py [--runs 8] [--stop-time 30] [--repeat 3]
                                       [--system SSP ... | --native] [--workers N ...] [--append]
                                       [--out benchmarks/sweep.md]

Each measurement is one ``tora-cosim sweep --workers N --no-progress`` process (with
tora-cosim's bytecode written first, as an installed package has it), timed from its
start to its exit: starting Python, planning, starting the local cluster and
its worker processes, shipping the system file, all runs, writing the tables, stopping
the cluster.  The points are a grid over controller.Ac1, so no run is reused (every
command writes into a fresh folder).  With --repeat the order alternates 1, 2, 1, 2, ...
(--workers chooses the counts, default 1 and 2) and the median per worker count is used.
The report gives the ratio (1-worker time / 2-worker time) per system where both were
measured and, with several systems, their ratio at each worker count.  --append adds
the section to the file instead of rewriting it.  Other processes on the machine
distort the ratios: the load average is recorded.

Where the time goes: each command's sweep.csv gives every run's own wall time on its
worker (``wall_time``: simulate and metrics); their sum over the worker count, taken
from the whole command's time, is the fixed cost (Python start, planning, the cluster,
shipping the system, the tables), assuming the runs spread evenly over the workers.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def measure(system: Path, workers: int, runs: int, stop_time: float, out: Path) -> tuple[float, float]:
    """Wall time in s of one whole sweep command, and the sum of its runs' own wall times."""
    command = [sys.executable, "-m", "orchestrator.tora.cli", "sweep", "--system", str(system),
               "--grid", f"controller.Ac1=-2:-0.25:{runs}", "--stop-time", f"{stop_time:g}",
               "--workers", str(workers), "--out", str(out), "--no-progress"]
    began = time.perf_counter()
    completed = subprocess.run(command, capture_output=True, text=True)
    elapsed = time.perf_counter() - began
    if completed.returncode != 0:
        raise SystemExit(f"sweep failed ({completed.returncode}): {completed.stderr.strip()[-500:]}")
    with open(out / "sweep.csv", newline="") as table:
        rows = list(csv.DictReader(table))
    if len(rows) != runs or any(row["status"] != "ok" for row in rows):
        raise SystemExit(f"sweep of {system.name}: expected {runs} ok rows in {out / 'sweep.csv'}")
    return elapsed, sum(float(row["wall_time"]) for row in rows)


def byte_compile_the_package() -> None:
    """Write the bytecode of tora-cosim's own packages, as ``pip install`` does: in an
    editable checkout with PYTHONDONTWRITEBYTECODE set every command would compile
    them again (about 50 ms of each command's start, which no user pays)."""
    import compileall

    root = HERE.parent
    for package in ("orchestrator", "controller", "fmus"):
        compileall.compile_dir(str(root / package), quiet=1)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--stop-time", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--system", type=Path, action="append", default=[],
                        help="SSP file (repeatable; default: a fresh build of ToraClosedLoop.ssp)")
    parser.add_argument("--native", action="store_true",
                        help="without --system: ToraClosedLoopNative.ssp of the fresh build too, measured first")
    parser.add_argument("--workers", type=int, action="append", default=[],
                        help="worker count to measure (repeatable; default 1 and 2)")
    parser.add_argument("--append", action="store_true", help="append the section to --out instead of rewriting it")
    parser.add_argument("--out", type=Path, default=HERE / "sweep.md")
    args = parser.parse_args(argv)
    counts = args.workers or [1, 2]
    if any(count < 1 for count in counts):
        parser.error("--workers must be at least 1")
    byte_compile_the_package()
    load_before = os.getloadavg()
    started = datetime.datetime.now().astimezone()
    times: dict[tuple[str, int], list[float]] = {}
    in_runs: dict[tuple[str, int], list[float]] = {}
    with tempfile.TemporaryDirectory(prefix="tora-sweep-bench-") as folder:
        folder = Path(folder)
        systems = list(args.system)
        if not systems:
            from orchestrator.tora.constants import NATIVE_SYSTEM_FILE, SYSTEM_FILE

            subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "build", "--out", str(folder / "build")],
                           check=True, capture_output=True)
            systems = [folder / "build" / SYSTEM_FILE]
            if args.native:
                native = folder / "build" / NATIVE_SYSTEM_FILE
                if not native.is_file():
                    raise SystemExit(f"tora-cosim build wrote no {NATIVE_SYSTEM_FILE} (no C compiler?)")
                systems.insert(0, native)
        elif args.native:
            parser.error("--native applies to the fresh build only; give the native SSP with --system")
        for repeat in range(args.repeat):
            for system in systems:
                for workers in counts:
                    out = folder / f"out-{system.stem}-{workers}-{repeat}"
                    elapsed, run_time = measure(system, workers, args.runs, args.stop_time, out)
                    times.setdefault((system.name, workers), []).append(elapsed)
                    in_runs.setdefault((system.name, workers), []).append(run_time)
                    print(f"{system.name}, {workers} worker(s): {args.runs} runs of {args.stop_time:g} s "
                          f"in {elapsed:.2f} s", flush=True)
    load_after = os.getloadavg()
    median = {key: statistics.median(values) for key, values in times.items()}
    command = " ".join(argv if argv is not None else sys.argv[1:])
    lines = [] if args.append else ["# Sweep scaling, whole commands", ""]
    lines += [
        f"## {args.runs} runs of {args.stop_time:g} s",
        "",
        f"Generated by `python benchmarks/sweep_scaling.py {command}` "
        f"({'appended to' if args.append else 'rewrites'} this file) on {started:%Y-%m-%d %H:%M %Z}: `tora-cosim "
        f"sweep` of {args.runs} runs of {args.stop_time:g} s each, medians of {args.repeat}; load average "
        f"before/after {load_before[0]:.2f} / {load_after[0]:.2f}, {os.cpu_count()} cores.",
        "",
        "| system | " + " | ".join(f"{n} worker(s), median s" for n in counts)
        + (" | 1 / 2 workers" if {1, 2} <= set(counts) else "")
        + " | " + " | ".join(f"runs ({n} worker(s)), s" for n in counts) + " |",
        "|---|" + "---|" * (2 * len(counts) + ({1, 2} <= set(counts))),
    ]
    names = list(dict.fromkeys(name for name, _ in times))
    for system in names:
        cells = [f"{median[(system, n)]:.2f}" for n in counts]
        if {1, 2} <= set(counts):
            cells.append(f"{median[(system, 1)] / median[(system, 2)]:.2f}×")
        cells += [", ".join(f"{v:.2f}" for v in times[(system, n)]) for n in counts]
        lines.append(f"| {system} | " + " | ".join(cells) + " |")
    lines += ["", "Where the time goes (medians): the runs' own wall times on their workers (simulate and metrics), "
              "summed, and the rest of the whole command taken as fixed cost (whole − sum / workers).", "",
              "| system | workers | whole command, s | sum of run wall times, s | per run, s | fixed cost, s |",
              "|---|---|---|---|---|---|"]
    for system in names:
        for n in counts:
            whole, runs_sum = median[(system, n)], statistics.median(in_runs[(system, n)])
            lines.append(f"| {system} | {n} | {whole:.2f} | {runs_sum:.2f} | {runs_sum / args.runs:.3f} | "
                         f"{whole - runs_sum / n:.2f} |")
    for other in names[1:]:
        for n in counts:
            lines.append(f"\n{other} / {names[0]} at {n} worker(s): "
                         f"{median[(other, n)] / median[(names[0], n)]:.2f}×")
    text = "\n".join(lines) + "\n"
    if args.append and args.out.exists():
        text = args.out.read_text() + "\n" + text
    args.out.write_text(text)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
