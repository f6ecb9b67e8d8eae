"""Per-step cost of FMI 3.0 against FMI 2.0 slaves in our master: the same trivial
test FMU (tests/data/fmi3_probe.c, built as FMI 2.0 and as FMI 3.0), two instances in
a closed loop with Float64, Int32 and Boolean connections, with the C kernel and with
the Python loop (ORCHESTRATOR_PURE_PYTHON=1), Gauss-Seidel, no observers.

Each configuration runs in a fresh interpreter, the rounds interleaved; the report gives
medians and the FMI 3.0 / FMI 2.0 ratio measured in this one invocation (the machine is
shared: compare ratios, not absolute times from different runs).

    python benchmarks/fmi3_step.py [--steps 200000] [--reps 7] [--build build] [--out benchmarks/fmi3.md]

(the Python loop makes a tenth of the steps).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

WORKER = """
import json, sys, time
from orchestrator.master import Connection
from orchestrator.session import open_execution
a, b, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
connections = [Connection("a", "y", "b", "u"), Connection("b", "x", "a", "u"), Connection("a", "count", "b", "n"),
               Connection("a", "flag_out", "b", "flag")]
values = {"a": {"k": -0.75, "bias": 1.0, "flag": True}, "b": {"k": 1.5}}
with open_execution([("a", a), ("b", b)], connections, values, start_time=0.0, stop_time=steps * 1e-3,
                    step_size=1e-3) as execution:
    execution.initialize()
    execution.run_until(1000)  # warm-up: the kernel is built and loaded
    began = time.perf_counter()
    execution.run_until(steps)
    elapsed = time.perf_counter() - began
print(json.dumps({"per_step_us": elapsed / (steps - 1000) * 1e6}))
"""


#: The TORA closed loop of the native FMUs (an SSP file), stepped by hand like WORKER.
SYSTEM_WORKER = """
import json, sys, time
from orchestrator.session import open_execution, prepared_system
system, steps = sys.argv[1], int(sys.argv[2])
with prepared_system(system, stop_time=steps * 1e-3, step_size=1e-3) as p:
    with open_execution(p.components, p.connections, p.start_values, start_time=p.start_time,
                        stop_time=p.stop_time, step_size=p.step_size) as execution:
        execution.initialize()
        execution.run_until(1000)
        began = time.perf_counter()
        execution.run_until(steps)
        elapsed = time.perf_counter() - began
print(json.dumps({"per_step_us": elapsed / (steps - 1000) * 1e6}))
"""


def _per_step(worker: str, arguments: list[str], pure_python: bool) -> float:
    env = dict(os.environ, ORCHESTRATOR_PURE_PYTHON="1" if pure_python else "0")
    done = subprocess.run([sys.executable, "-c", worker, *arguments], capture_output=True, text=True, env=env,
                          cwd=ROOT, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])["per_step_us"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--reps", type=int, default=7)
    parser.add_argument("--out", type=Path, default=HERE / "fmi3.md")
    parser.add_argument("--build", type=Path, default=None,
                        help="a tora-cosim build folder: also the native closed loop, FMI 3.0 against FMI 2.0")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from tests.fmi3_fmus import build_probes

    with tempfile.TemporaryDirectory(prefix="fmi3-bench-") as tmp:
        probes = build_probes(Path(tmp))
        configs = [(version, loop) for loop in ("C kernel", "Python loop") for version in ("FMI 2.0", "FMI 3.0")]
        times: dict[tuple[str, str], list[float]] = {c: [] for c in configs}
        for _ in range(args.reps):
            for version, loop in configs:
                fmu = probes["Probe2" if version == "FMI 2.0" else "Probe3"]
                steps = args.steps if loop == "C kernel" else args.steps // 10  # the Python loop is slower
                times[(version, loop)].append(_per_step(WORKER, [str(fmu), str(fmu), str(steps)],
                                                        loop == "Python loop"))
        systems = {"FMI 2.0": args.build / "ToraClosedLoopNative.ssp",
                   "FMI 3.0": args.build / "fmi3" / "ToraClosedLoopNative.ssp"} if args.build else {}
        tora: dict[str, list[float]] = {version: [] for version in systems}
        for _ in range(args.reps if systems else 0):
            for version, system in systems.items():
                tora[version].append(_per_step(SYSTEM_WORKER, [str(system), str(args.steps // 4)], False))
    command = f"python benchmarks/fmi3_step.py --steps {args.steps} --reps {args.reps}"
    command += f" --build {args.build}" if args.build else ""
    lines = ["# FMI 3.0 against FMI 2.0: per-step cost", "",
             f"`{command}`: two instances of the probe"
             " FMU (tests/data/fmi3_probe.c) in a closed loop (Float64, Int32, Boolean connections), Gauss-Seidel,"
             " no observers (the Python loop makes a tenth of the steps); medians of fresh interpreters, rounds"
             " interleaved.", "",
             "| loop | FMI 2.0 µs/step, median (best) | FMI 3.0 µs/step, median (best) |"
             " FMI 3.0 / FMI 2.0, medians (bests) |", "|---|---|---|---|"]
    for loop in ("C kernel", "Python loop"):
        two, three = times[("FMI 2.0", loop)], times[("FMI 3.0", loop)]
        m2, m3, b2, b3 = statistics.median(two), statistics.median(three), min(two), min(three)
        lines.append(f"| {loop} | {m2:.3f} ({b2:.3f}) | {m3:.3f} ({b3:.3f}) | {m3 / m2:.3f} ({b3 / b2:.3f}) |")
    if tora:
        two, three = tora["FMI 2.0"], tora["FMI 3.0"]
        m2, m3, b2, b3 = statistics.median(two), statistics.median(three), min(two), min(three)
        lines += ["", f"With `--build DIR`: the all-native TORA closed loop (DIR/ToraClosedLoopNative.ssp against"
                  f" DIR/fmi3/ToraClosedLoopNative.ssp, {args.steps // 4} steps, C kernel):", "",
                  "| system | FMI 2.0 µs/step, median (best) | FMI 3.0 µs/step, median (best) |"
                  " FMI 3.0 / FMI 2.0, medians (bests) |", "|---|---|---|---|",
                  f"| ToraClosedLoopNative | {m2:.3f} ({b2:.3f}) | {m3:.3f} ({b3:.3f}) | {m3 / m2:.3f} ({b3 / b2:.3f}) |"]
    lines += ["", "On a loaded machine the best of the rounds is the steadier estimate of the cost itself."]
    report = "\n".join(lines) + "\n"
    args.out.write_text(report)
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
