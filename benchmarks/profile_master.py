"""Where our master's time goes: cProfile and pyinstrument of one run.

    python benchmarks/profile_master.py [--stop-time 30] [--system null|real] [--out benchmarks/profile.md]

Profiles ``orchestrator.api.simulate`` (Gauss-Seidel, record=False) on the Null system
(or the real FMUs), each profiler in a fresh interpreter.  Set
``ORCHESTRATOR_PURE_PYTHON=1`` to profile the Python loop rather than the C kernel.
Writes benchmarks/profile.md (overwritten).  Not part of the test suite; the speed
comparison itself is benchmarks/run.py.
"""

from __future__ import annotations

import argparse
import datetime
import io
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import run as bench  # benchmarks/run.py: builds the real and the Null systems

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def profile_cprofile(spec: dict) -> dict:
    import cProfile
    import pstats

    from orchestrator import api

    profiler = cProfile.Profile()
    profiler.enable()
    api.simulate(spec["ssp"], stop_time=spec["stop_time"], algorithm="gauss-seidel", record=False)
    profiler.disable()
    stream = io.StringIO()
    stats = pstats.Stats(profiler, stream=stream)
    stats.sort_stats("tottime").print_stats(18)
    text = stream.getvalue()
    start = text.find("   ncalls")
    lines = [line for line in text[start:].splitlines() if line.strip()]
    cleaned = []
    for line in lines:
        line = line.replace(str(ROOT) + "/", "")
        for marker in ("/resources/pythonfmu/", "site-packages/"):
            if marker in line:
                head, _, tail = line.partition(marker)
                prefix = head.rsplit(" ", 1)[0]
                line = f"{prefix} {'pythonfmu/' if 'pythonfmu' in marker else ''}{tail}"
        cleaned.append(line)
    return dict(text="\n".join(cleaned))


def profile_pyinstrument(spec: dict) -> dict:
    from pyinstrument import Profiler

    from orchestrator import api

    profiler = Profiler(interval=0.0002)
    profiler.start()
    api.simulate(spec["ssp"], stop_time=spec["stop_time"], algorithm="gauss-seidel", record=False)
    profiler.stop()
    text = profiler.output_text(unicode=False, color=False, show_all=False)
    start = text.find("Execution.run")
    block = text[start:].splitlines() if start >= 0 else text.splitlines()
    keep = []
    for line in block:
        if "_GeneratorContextManager" in line or "prepared_system" in line:
            break
        keep.append(line.rstrip())
    return dict(text="\n".join(keep[:40]))


PROFILERS = {"cprofile": profile_cprofile, "pyinstrument": profile_pyinstrument}


def run_worker(spec: dict) -> None:
    try:
        line = json.dumps({"ok": True, **PROFILERS[spec["kind"]](spec)})
    except BaseException as error:  # reported to the driver, one line
        line = json.dumps({"ok": False, "error": f"{type(error).__name__}: {error}"[:500]})
    sys.stdout.write("\nRESULT " + line + "\n")
    sys.stdout.flush()
    os._exit(0)  # the plain pythonfmu Null FMUs keep pythonfmu's exit hook


def call(spec: dict, env: dict, timeout: float = 900) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(spec)]
    try:
        process = subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": "timed out"}
    lines = [line for line in process.stdout.splitlines() if line.startswith("RESULT ")]
    if not lines:
        tail = (process.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"ok": False, "error": f"exit code {process.returncode}: {tail}"}
    return json.loads(lines[-1][len("RESULT "):])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--stop-time", type=float, default=30.0)
    parser.add_argument("--system", choices=("null", "real"), default="null")
    parser.add_argument("--out", type=Path, default=HERE / "profile.md")
    args = parser.parse_args(argv)
    if args.worker:
        run_worker(json.loads(args.worker))
        return 0
    started = datetime.datetime.now().astimezone()
    with tempfile.TemporaryDirectory(prefix="tora-profile-") as tmp:
        print(f"building into {tmp} ...", flush=True)
        system = bench.prepare(Path(tmp))[args.system]
        env = dict(os.environ, TORA_COSIM_FMU_STDERR="0")
        profiles = {}
        for kind in PROFILERS:
            outcome = call(dict(kind=kind, stop_time=args.stop_time, ssp=str(system["ssp"])), env)
            profiles[kind] = outcome.get("text") if outcome["ok"] else f"failed: {outcome['error']}"
            print(f"{kind}: {'done' if outcome['ok'] else outcome['error']}", flush=True)
    loop = "the Python loop" if os.environ.get("ORCHESTRATOR_PURE_PYTHON", "") not in ("", "0") else "the C kernel"
    lines = [
        f"# Our master's hot path ({'Null FMUs' if args.system == 'null' else 'real FMUs'}, {loop})",
        "",
        f"Generated by `python benchmarks/profile_master.py{' ' + ' '.join(argv or sys.argv[1:]) if (argv or sys.argv[1:]) else ''}` "
        f"(rewrites this file) on {started:%Y-%m-%d %H:%M %Z}: Gauss-Seidel, {args.stop_time:g} s at 1 ms.",
    ]
    for kind, title in (("cprofile", "cProfile (tottime; the profiler inflates small calls)"),
                        ("pyinstrument", "pyinstrument (statistical, 0.2 ms interval)")):
        lines += ["", f"## {title}", "", "```", profiles.get(kind) or "", "```"]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
