"""Master overhead benchmark: our master against a hand loop and four other masters.

    python benchmarks/run.py [--reps-real 5] [--reps-null 9] [--stop-time 30] [--only SUBSTRING]
                             [--reps-native 3] [--native-stop-time 300] [--out benchmarks/results.md]

Builds the project's FMUs and ToraClosedLoop.ssp (``tora-cosim build``), two Null
FMUs that do nothing behind the same interface (``pythonfmu build`` of
benchmarks/null_fmus/*.py) and an SSP of the same shape, all in a temporary folder.
Then it runs every configuration (master x system) in a fresh interpreter of its own,
several times, repetitions interleaved (round 1 of every configuration, then round 2,
...) so that a change of load on the machine spreads over all of them, and writes
benchmarks/results.md (overwritten each run): medians, ratios to the hand loop
measured in the same invocation, and the split of each step into time inside the
FMUs and master overhead.

Master overhead = (master with Null FMUs) - (hand loop with Null FMUs), per step;
time inside the FMUs = (master with real FMUs) - (its master overhead).  The hand
loop with Null FMUs is what the six FMI calls of a step cost in a Python process
(pythonfmu's own call path included), so that is the floor for any master here.

The native comparison (its own section of the report) runs ToraClosedLoopNative.ssp
(both FMUs in C, built by ``tora-cosim build``) and, for the same configurations of our
master, the pythonfmu system, for --native-stop-time (300 s by default): a hand-written C
loop over the two native FMUs (benchmarks/native/hand_loop.c, compiled here with cc
against fmpy's FMI headers), our master (C kernel and Python loop), libcosimpy, ecospy
in-process and the ecos program of the ecospy wheel.

The workers are in benchmarks/workers.py (``python benchmarks/workers.py SPEC``), the
report in benchmarks/report.py.  Not part of the test suite.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from report import render

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STEP = 0.001
SIGNALS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


class Config:
    """One row: a worker kind and its options, run on each of ``systems``.  A config of
    the native section runs for --native-stop-time on "native" (ToraClosedLoopNative.ssp)
    and "pythonfmu" (ToraClosedLoop.ssp, the same FMUs as "real")."""

    def __init__(self, name: str, kind: str, algorithm: str, note: str, systems=("real", "null"), native=False,
                 **extra):
        self.name, self.kind, self.algorithm, self.note, self.systems, self.extra = name, kind, algorithm, note, systems, extra
        self.native = native


def _native(name: str, kind: str, algorithm: str, note: str, systems=("native",), **extra) -> Config:
    return Config(name, kind, algorithm, note, systems=systems, native=True, **extra)


#: Systems of the native section whose runs are compared with the same configuration on the other.
NATIVE_SYSTEMS = ("native", "pythonfmu")


CONFIGS = [
    Config("hand loop, Gauss-Seidel", "hand", "gauss-seidel", "6 raw FMI calls a step: set 9/do/get Q1, set Q1/do/get 9"),
    Config("hand loop, Jacobi", "hand", "jacobi", "the same 6 calls, Jacobi order; response_delay=1 (real FMUs)"),
    Config("ours, Gauss-Seidel", "ours", "gauss-seidel", "simulate(record=False); Python loop (ORCHESTRATOR_PURE_PYTHON=1, "
           "as all rows without \"C kernel\")", observer="none"),
    Config("ours, Jacobi", "ours", "jacobi", 'simulate(record=False, parameter_set="jacobi")', observer="none"),
    Config("ours, Gauss-Seidel, record=True", "ours", "gauss-seidel", "Recorder observer (DataFrame built after the loop)",
           observer="record"),
    Config("ours, Gauss-Seidel, CSV", "ours", "gauss-seidel", "record=False, output=CSV (CsvWriter observer)", observer="csv"),
    Config("ours, Gauss-Seidel (C kernel)", "ours", "gauss-seidel", "simulate(record=False); the C stepping kernel "
           "(orchestrator/stepper.py), compiled before the runs", observer="none", kernel=True),
    Config("ours, Jacobi (C kernel)", "ours", "jacobi", 'simulate(record=False, parameter_set="jacobi"); C kernel',
           observer="none", kernel=True),
    Config("ours, Gauss-Seidel (C kernel, record=True)", "ours", "gauss-seidel", "Recorder observer; C kernel",
           observer="record", kernel=True),
    Config("ours, Gauss-Seidel (C kernel, CSV)", "ours", "gauss-seidel", "CsvWriter observer; C kernel", observer="csv",
           kernel=True),
    Config("libcosimpy, 0 worker threads", "libcosim", "jacobi",
           'SSP copy with `<osp:FixedStepAlgorithm numWorkerThreads="0">`; applies the first parameter set (jacobi)',
           threads="0"),
    Config("libcosimpy, default threads", "libcosim", "jacobi",
           "the SSP as built (libcosim's default pool: one spinning worker per core)", threads=None, systems=("null",)),
    Config("ecospy, 1 core", "ecos", "jacobi", "`os.sched_setaffinity(0, {cpu})` before loading the library; "
           'init(parameter_set="jacobi")'),
    Config("fmpy simulate_ssp", "fmpy_ssp", "jacobi", "float-accumulated time, no initial propagation; "
           "response_delay=1 through its parameter_set argument"),
    Config("cofmupy as shipped", "cofmupy", "jacobi", "JSON config, cosim_method jacobi; only the fmpy 0.3.32 "
           "stepSize shim (all cofmupy rows have it); it sets start values with setReal only, so the Jacobi rows "
           "run with response_delay=0", typed_getters=False, once=True),
    Config("cofmupy, Jacobi (typed getters)", "cofmupy", "jacobi",
           "Fmu2Handler.step reads Integer/Boolean outputs with their own getter", typed_getters=True),
    Config("cofmupy, Gauss-Seidel (typed getters)", "cofmupy", "gauss-seidel",
           "as above, cosim_method gauss_seidel, order controller, plant", typed_getters=True),
    _native("C hand loop, Gauss-Seidel", "hand_c", "gauss-seidel", "benchmarks/native/hand_loop.c (cc -O2), "
            "the 6 FMI calls a step through function pointers from dlsym; no master"),
    _native("C hand loop, Jacobi", "hand_c", "jacobi", "the same, Jacobi order; response_delay=1 (fmi2SetInteger "
            "before initialization)"),
    _native("ours, Gauss-Seidel (C kernel)", "ours", "gauss-seidel", "simulate(record=False); C kernel",
            systems=NATIVE_SYSTEMS, observer="none", kernel=True),
    _native("ours, Jacobi (C kernel)", "ours", "jacobi", 'simulate(record=False, parameter_set="jacobi"); C kernel',
            systems=NATIVE_SYSTEMS, observer="none", kernel=True),
    _native("ours, Gauss-Seidel (C kernel, record=True)", "ours", "gauss-seidel", "Recorder observer; C kernel",
            systems=NATIVE_SYSTEMS, observer="record", kernel=True),
    _native("ours, Gauss-Seidel (Python loop)", "ours", "gauss-seidel", "simulate(record=False); "
            "ORCHESTRATOR_PURE_PYTHON=1", systems=NATIVE_SYSTEMS, observer="none"),
    _native("ours, Jacobi (Python loop)", "ours", "jacobi", 'simulate(record=False, parameter_set="jacobi"); '
            "ORCHESTRATOR_PURE_PYTHON=1", systems=NATIVE_SYSTEMS, observer="none"),
    _native("libcosimpy, 0 worker threads", "libcosim", "jacobi", "as above, on the native SSP", threads="0"),
    _native("ecospy, 1 core", "ecos", "jacobi", "as above, on the native SSP (in-process, its loop timed)"),
    _native("ecos program", "ecos_program", "jacobi", "the ecos executable of the ecospy wheel: `ecos simulate "
            "--noParallel --noCsv --parameterSet jacobi` (CSV off: it would log all 100+ variables a step)"),
]


def _run(command: list[str], **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, **kwargs)
    if result.returncode != 0:
        raise SystemExit(f"failed: {shlex.join(command)}\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}")
    return result


def compile_hand_loop(tmp: Path) -> Path:
    """benchmarks/native/hand_loop.c, compiled with cc -O2 against fmpy's FMI 2.0 headers."""
    import fmpy

    compiler = shutil.which("cc")
    if compiler is None:
        raise SystemExit("no C compiler (cc) on PATH: the C hand loop cannot be built")
    headers = Path(fmpy.__file__).parent / "c-code"
    program = tmp / "hand_loop"
    _run([compiler, "-std=c99", "-O2", "-Wall", "-Werror", f"-I{headers}", str(HERE / "native" / "hand_loop.c"),
          "-o", str(program), "-ldl"])
    return program


def ecos_program(tmp: Path) -> Path:
    """An executable copy of the ecos program of the ecospy wheel.

    ecospy 0.7.2's wheel (PyPI) ships ecospy/binaries/ecos without the executable bit;
    a copy with the bit set is the same program."""
    import importlib.util
    import stat

    spec = importlib.util.find_spec("ecospy")  # an import would load libecosc.so (needs LD_LIBRARY_PATH)
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("ecospy is not installed (the ecos program comes with its wheel)")
    shipped = Path(spec.submodule_search_locations[0]) / "binaries" / "ecos"
    if os.access(shipped, os.X_OK):
        raise SystemExit(f"{shipped} is executable now: run it in place, drop the copy")
    program = tmp / "ecos"
    shutil.copy2(shipped, program)
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    return program


def prepare(tmp: Path) -> dict:
    """Build real, native and Null FMUs and their SSPs (and the libcosim variants) in tmp;
    compile the C hand loop and copy the ecos program there."""
    real_dir, null_dir = tmp / "build", tmp / "null"
    _run([sys.executable, "-m", "orchestrator.tora.cli", "build", "--out", str(real_dir)], cwd=ROOT)
    null_dir.mkdir()
    for script in ("null_controller.py", "null_plant.py"):
        # Plain pythonfmu build, from a copy so no __pycache__ lands in benchmarks/.
        staged = tmp / "null-src" / script
        staged.parent.mkdir(exist_ok=True)
        shutil.copy2(HERE / "null_fmus" / script, staged)
        _run([sys.executable, "-m", "pythonfmu", "build", "-f", str(staged), "-d", str(null_dir)], cwd=tmp)
    from fmpy import read_model_description

    from orchestrator import stepper

    if stepper.library() is None:  # compiled once into the user's cache, before any timed run
        print("no C stepping kernel (no C compiler?): the C kernel rows will fail", flush=True)
    from orchestrator.ssp import ComponentSpec, SystemSpec, fmu_connectors, write_ssp
    from orchestrator.tora.system import closed_loop_connections

    connections = closed_loop_connections()
    components = []
    for instance, model in (("controller", "NullController"), ("plant", "NullPlant")):
        description = read_model_description(null_dir / f"{model}.fmu", validate=False)
        inputs = [c.target_variable for c in connections if c.target_instance == instance]
        components.append(ComponentSpec(instance, null_dir / f"{model}.fmu",
                                        connectors=fmu_connectors(description.modelVariables, inputs)))
    null_ssp = write_ssp(null_dir / "NullClosedLoop.ssp",
                         SystemSpec("NullClosedLoop", components, connections, step_size=STEP, start_time=0.0,
                                    stop_time=30.0))
    from orchestrator.tora.constants import INSTANCE_OF_MODEL, NATIVE_INSTANCE_OF_MODEL, NATIVE_SYSTEM_FILE, SYSTEM_FILE

    def fmus_of(instance_of_model: dict[str, str]) -> dict[str, Path]:
        return {instance: real_dir / f"{model}.fmu" for model, instance in instance_of_model.items()}

    native_ssp = real_dir / NATIVE_SYSTEM_FILE
    if not native_ssp.is_file():
        raise SystemExit(f"tora-cosim build wrote no {NATIVE_SYSTEM_FILE} (no C compiler?)")
    systems = {
        "real": dict(ssp=real_dir / SYSTEM_FILE, jacobi_set=True, fmus=fmus_of(INSTANCE_OF_MODEL)),
        "null": dict(ssp=null_ssp, jacobi_set=False,
                     fmus={"controller": null_dir / "NullController.fmu", "plant": null_dir / "NullPlant.fmu"}),
        "native": dict(ssp=native_ssp, jacobi_set=True, fmus=fmus_of(NATIVE_INSTANCE_OF_MODEL)),
    }
    for system in systems.values():
        system["ssp_threads0"] = _with_worker_threads(system["ssp"], "0")
    systems["pythonfmu"] = systems["real"]
    programs = dict(hand_c=compile_hand_loop(tmp), ecos_program=ecos_program(tmp))
    return systems, programs


def _with_worker_threads(ssp: Path, count: str) -> Path:
    """A copy of the SSP whose osp:FixedStepAlgorithm has numWorkerThreads=count."""
    import zipfile

    target = ssp.with_name(ssp.stem + f"-threads{count}.ssp")
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as sink:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                assert text.count("<osp:FixedStepAlgorithm ") == 1
                text = text.replace("<osp:FixedStepAlgorithm ", f'<osp:FixedStepAlgorithm numWorkerThreads="{count}" ')
                data = text.encode()
            sink.writestr(item, data)
    return target


def worker_command(spec: dict) -> list[str]:
    return [sys.executable, str(HERE / "workers.py"), json.dumps(spec)]


def run_once(spec: dict, env: dict, timeout: float) -> dict:
    try:
        process = subprocess.run(worker_command(spec), capture_output=True, text=True, env=env, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": f"timed out after {timeout:.0f} s"}
    lines = [line for line in process.stdout.splitlines() if line.startswith("RESULT ")]
    if not lines:
        tail = (process.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"ok": False, "error": f"exit code {process.returncode}: {tail}"[:500]}
    return json.loads(lines[-1][len("RESULT "):])


def short_command(spec: dict) -> str:
    """The worker command as documented (paths shortened)."""
    shown = {k: v for k, v in spec.items() if k not in ("tmp",)}
    return "python benchmarks/workers.py '" + json.dumps(shown) + "'"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps-real", type=int, default=5, help="repetitions with the real FMUs (default 5)")
    parser.add_argument("--reps-null", type=int, default=9, help="repetitions with the Null FMUs (default 9)")
    parser.add_argument("--stop-time", type=float, default=30.0)
    parser.add_argument("--reps-native", type=int, default=3,
                        help="repetitions of the native comparison, per system (default 3)")
    parser.add_argument("--native-stop-time", type=float, default=300.0,
                        help="stop time of the native comparison, in s (default 300)")
    parser.add_argument("--only", action="append", default=[], help="run only configurations whose name contains this")
    parser.add_argument("--out", type=Path, default=HERE / "results.md")
    parser.add_argument("--timeout", type=float, default=600.0, help="per run, in s")
    args = parser.parse_args(argv)

    steps = round(args.stop_time / STEP)
    native_steps = round(args.native_stop_time / STEP)
    configs = [c for c in CONFIGS if not args.only or any(s.lower() in c.name.lower() for s in args.only)]
    started = datetime.datetime.now().astimezone()
    load_before = os.getloadavg()
    cpu = sorted(os.sched_getaffinity(0))[-1]
    with tempfile.TemporaryDirectory(prefix="tora-bench-") as tmp:
        tmp = Path(tmp)
        print(f"building into {tmp} ...", flush=True)
        systems, programs = prepare(tmp)
        env = dict(os.environ)
        lib = str(Path(sys.prefix) / "lib")  # libecosc.so needs libtbb.so.12 from the tbb wheel
        env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (lib, env.get("LD_LIBRARY_PATH")) if p)
        env["TORA_COSIM_FMU_STDERR"] = "0"
        jobs = []  # (config, system name, spec, reps)
        for config in configs:
            for system_name in config.systems:
                system = systems[system_name]
                stop_time, config_steps = (args.native_stop_time, native_steps) if config.native else (args.stop_time, steps)
                spec = dict(kind=config.kind, algorithm=config.algorithm, stop_time=stop_time, steps=config_steps,
                            ssp=str(system["ssp"]), jacobi_set=system["jacobi_set"],
                            fmus={k: str(v) for k, v in system["fmus"].items()})
                if config.kind in programs:
                    spec["program"] = str(programs[config.kind])
                if config.kind == "libcosim" and config.extra.get("threads") == "0":
                    spec["ssp"] = str(system["ssp_threads0"])
                if config.kind == "ours":
                    spec["observer"] = config.extra["observer"]
                    spec["kernel"] = config.extra.get("kernel", False)
                if config.kind == "ecos":
                    spec["cpu"] = cpu
                if config.kind == "cofmupy":
                    spec["typed_getters"] = config.extra["typed_getters"]
                if config.extra.get("once"):
                    reps = 1
                elif config.native:
                    reps = args.reps_native
                else:
                    reps = args.reps_real if system_name == "real" else args.reps_null
                jobs.append((config, system_name, spec, reps))
        results = {(c.name, s): [] for c, s, _, _ in jobs}
        errors: dict[tuple[str, str], str] = {}
        run_counter = 0
        for round_index in range(max(reps for *_, reps in jobs)):
            for config, system_name, spec, reps in jobs:
                key = (config.name, system_name)
                if round_index >= reps or key in errors:
                    continue
                run_counter += 1
                run_dir = tmp / "runs" / str(run_counter)
                run_dir.mkdir(parents=True)
                spec = dict(spec, tmp=str(run_dir))
                worker_env = dict(env, TMPDIR=str(run_dir))
                outcome = run_once(spec, worker_env, args.timeout)
                shutil.rmtree(run_dir, ignore_errors=True)
                if outcome["ok"]:
                    results[key].append(outcome)
                    per_step = outcome["loop"] / outcome["steps"] * 1e6
                    print(f"round {round_index + 1}: {config.name} [{system_name}] "
                          f"{outcome['loop']:.3f} s, {per_step:.1f} us/step", flush=True)
                else:
                    errors[key] = outcome["error"]
                    print(f"round {round_index + 1}: {config.name} [{system_name}] FAILED: {outcome['error']}", flush=True)
        load_after = os.getloadavg()
        command_examples = {}
        for config, system_name, spec, _ in jobs:
            shown = dict(spec)
            for key in ("ssp", "program"):
                if key in shown:
                    shown[key] = shown[key].replace(str(tmp), "$TMP")
            shown["fmus"] = {k: v.replace(str(tmp), "$TMP") for k, v in shown["fmus"].items()}
            command_examples[(config.name, system_name)] = short_command(shown)
    report = render(configs, jobs, results, errors, command_examples, dict(
        started=started, load_before=load_before, load_after=load_after, steps=steps, stop_time=args.stop_time,
        argv=argv if argv is not None else sys.argv[1:], cpu=cpu, reps_real=args.reps_real, reps_null=args.reps_null,
        reps_native=args.reps_native, native_stop_time=args.native_stop_time, native_steps=native_steps))
    args.out.write_text(report)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
