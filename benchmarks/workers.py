"""Benchmark workers: one configuration, one run, one JSON line.

    python benchmarks/workers.py SPEC      (SPEC: a JSON object, see benchmarks/run.py)

Each worker times only its loop (see ``TIMED`` in run.py), prints ``RESULT {json}``
and leaves with os._exit (the plain pythonfmu Null FMUs keep pythonfmu's exit hook,
which can abort a process at exit).
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import sys
import time
from pathlib import Path

STEP = 0.001
SIGNALS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


def _threads() -> int:
    return len(os.listdir("/proc/self/task"))


def worker_ours(spec: dict) -> dict:
    """orchestrator.api.simulate; the loop is Execution.run (all steps and observers).
    ``kernel``: the C stepping kernel (else ORCHESTRATOR_PURE_PYTHON=1, the Python loop)."""
    os.environ["ORCHESTRATOR_PURE_PYTHON"] = "0" if spec.get("kernel") else "1"
    from orchestrator import api
    from orchestrator.master import Execution

    loops, cpus, final, kernels = [], [], {}, []
    original = Execution.run

    def timed_run(self):
        began, cpu_began = time.perf_counter(), time.process_time()
        try:
            original(self)
        finally:
            loops.append(time.perf_counter() - began)
            cpus.append(time.process_time() - cpu_began)
            final.update(zip(self.columns, self.values.tolist()))
            kernels.append(any(kernel is not None for kernel in self._kernels.values()))

    Execution.run = timed_run
    options = dict(stop_time=spec["stop_time"], algorithm=spec["algorithm"], record=spec["observer"] == "record")
    if spec["observer"] == "csv":
        options["output"] = Path(spec["tmp"]) / "ours.csv"
    if spec["algorithm"] == "jacobi" and spec["jacobi_set"]:
        options["parameter_set"] = "jacobi"
    began = time.perf_counter()
    frame = api.simulate(spec["ssp"], **options)
    total = time.perf_counter() - began
    if frame is not None:
        assert len(frame) == spec["steps"] + 1
    if kernels[0] != bool(spec.get("kernel")):
        raise RuntimeError(f"the C kernel was {'not ' if not kernels[0] else ''}used")
    return dict(loop=loops[0], cpu=cpus[0], steps=spec["steps"], total=total, check=final.get("plant.q1"),
                threads=_threads())


def worker_hand(spec: dict) -> dict:
    """fmpy FMU2Slave, raw fmi2 functions, pre-resolved VRs, preallocated ctypes arrays."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    began = time.perf_counter()
    fmus, variables = {}, {}
    for instance in ("controller", "plant"):
        path = spec["fmus"][instance]
        description = read_model_description(path, validate=False)
        variables[instance] = {v.name: v.valueReference for v in description.modelVariables}
        fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(path, unzipdir=Path(spec["tmp"]) / instance),
                        modelIdentifier=description.coSimulation.modelIdentifier, instanceName=instance)
        fmu.instantiate(loggingOn=False)
        fmu.setupExperiment(startTime=0.0, stopTime=spec["stop_time"])
        if instance == "controller" and spec["algorithm"] == "jacobi" and spec["jacobi_set"]:
            fmu.setInteger([variables[instance]["response_delay"]], [1])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus[instance] = fmu
    controller, plant = fmus["controller"], fmus["plant"]
    vr = ctypes.c_uint
    c_in_vrs = (vr * 9)(*[variables["controller"][n] for n in SIGNALS])
    p_out_vrs = (vr * 9)(*[variables["plant"][n] for n in SIGNALS])
    c_out_vrs = (vr * 1)(variables["controller"]["Q1"])
    p_in_vrs = (vr * 1)(variables["plant"]["Q1"])
    c_in = (ctypes.c_double * 9)()  # plant outputs land here, controller inputs go from here
    p_in = (ctypes.c_double * 1)()  # controller Q1 lands here, plant Q1 goes from here
    cc, pc = controller.component, plant.component
    c_set, c_step, c_get = (controller._functions[f] for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
    p_set, p_step, p_get = (plant._functions[f] for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
    # Initial values along the connections (outside the timing).
    p_get(pc, p_out_vrs, 9, c_in)
    c_get(cc, c_out_vrs, 1, p_in)
    steps, h, t0 = spec["steps"], STEP, 0.0
    loop_began, cpu_began = time.perf_counter(), time.process_time()
    if spec["algorithm"] == "gauss-seidel":
        for k in range(steps):
            t = t0 + k * h
            if c_set(cc, c_in_vrs, 9, c_in) > 1:
                raise RuntimeError("controller fmi2SetReal")
            if c_step(cc, t, h, 1) > 1:
                raise RuntimeError(f"controller fmi2DoStep at {t}")
            if c_get(cc, c_out_vrs, 1, p_in) > 1:
                raise RuntimeError("controller fmi2GetReal")
            if p_set(pc, p_in_vrs, 1, p_in) > 1:
                raise RuntimeError("plant fmi2SetReal")
            if p_step(pc, t, h, 1) > 1:
                raise RuntimeError(f"plant fmi2DoStep at {t}")
            if p_get(pc, p_out_vrs, 9, c_in) > 1:
                raise RuntimeError("plant fmi2GetReal")
    else:
        for k in range(steps):
            t = t0 + k * h
            if c_set(cc, c_in_vrs, 9, c_in) > 1:
                raise RuntimeError("controller fmi2SetReal")
            if p_set(pc, p_in_vrs, 1, p_in) > 1:
                raise RuntimeError("plant fmi2SetReal")
            if c_step(cc, t, h, 1) > 1:
                raise RuntimeError(f"controller fmi2DoStep at {t}")
            if p_step(pc, t, h, 1) > 1:
                raise RuntimeError(f"plant fmi2DoStep at {t}")
            if c_get(cc, c_out_vrs, 1, p_in) > 1:
                raise RuntimeError("controller fmi2GetReal")
            if p_get(pc, p_out_vrs, 9, c_in) > 1:
                raise RuntimeError("plant fmi2GetReal")
    loop, cpu = time.perf_counter() - loop_began, time.process_time() - cpu_began
    check = c_in[0]
    for fmu in (controller, plant):
        fmu.terminate()
        fmu.freeInstance()
    return dict(loop=loop, cpu=cpu, steps=steps, total=time.perf_counter() - began, check=check, threads=_threads())


def worker_libcosim(spec: dict) -> dict:
    """libcosimpy from_ssp_file; step(1) (it initializes) untimed, then step(steps - 1) timed."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    began = time.perf_counter()
    execution = CosimExecution.from_ssp_file(spec["ssp"])
    threads = _threads()
    assert execution.step(1)
    steps = spec["steps"] - 1
    loop_began, cpu_began = time.perf_counter(), time.process_time()
    assert execution.step(steps)
    loop, cpu = time.perf_counter() - loop_began, time.process_time() - cpu_began
    return dict(loop=loop, cpu=cpu, steps=steps, total=time.perf_counter() - began, check=None, threads=threads)


def worker_ecos(spec: dict) -> dict:
    """ecospy pinned to one core; init() untimed, one step(steps) call timed."""
    os.sched_setaffinity(0, {spec["cpu"]})  # before the library starts any thread
    from ecospy import EcosSimulation

    began = time.perf_counter()
    with EcosSimulation(ssp_path=spec["ssp"], step_size=STEP) as sim:
        assert sim.init(parameter_set="jacobi" if spec["jacobi_set"] else None)
        loop_began, cpu_began = time.perf_counter(), time.process_time()
        sim.step(spec["steps"])
        loop, cpu = time.perf_counter() - loop_began, time.process_time() - cpu_began
        check = sim.get_real("plant::q1")
        threads = _threads()
        sim.terminate()
    return dict(loop=loop, cpu=cpu, steps=spec["steps"], total=time.perf_counter() - began, check=check,
                threads=threads, affinity=sorted(os.sched_getaffinity(0)))


def worker_fmpy_ssp(spec: dict) -> dict:
    """fmpy.ssp.simulation.simulate_ssp; the loop runs from the last instantiate_fmu
    returning to the first free_fmu call (both wrapped, once per FMU, no per-step cost)."""
    from types import SimpleNamespace

    import fmpy.ssp.simulation as simulation

    marks = {}
    instantiate, free = simulation.instantiate_fmu, simulation.free_fmu

    def timed_instantiate(*args, **kwargs):
        instantiate(*args, **kwargs)
        marks["start"], marks["cpu_start"] = time.perf_counter(), time.process_time()

    def timed_free(component):
        if "end" not in marks:
            marks["end"], marks["cpu_end"] = time.perf_counter(), time.process_time()
        free(component)

    simulation.instantiate_fmu, simulation.free_fmu = timed_instantiate, timed_free
    parameter_set = None
    if spec["jacobi_set"]:
        parameter_set = SimpleNamespace(parameters=[SimpleNamespace(name="controller.response_delay", value=1)])
    began = time.perf_counter()
    result = simulation.simulate_ssp(spec["ssp"], stop_time=spec["stop_time"], step_size=STEP,
                                     parameter_set=parameter_set)
    total = time.perf_counter() - began
    return dict(loop=marks["end"] - marks["start"], cpu=marks["cpu_end"] - marks["cpu_start"], steps=len(result), total=total,
                check=float(result["plant.q1"][-1]), threads=_threads())


def _cofmupy_typed_step(self, current_time, step_size, input_dict):
    """cofmupy 1.0.0's Fmu2Handler.step with one change: each output is read with the
    getter of its type (the original reads every output with getReal, which pythonfmu
    refuses for Integer and Boolean outputs)."""
    for name, value in input_dict.items():
        self.fmu.setReal([self.var_name2attr[name].valueReference], value)
    self.fmu.doStep(currentCommunicationPoint=current_time, communicationStepSize=step_size)
    result = {}
    for name in self.get_output_names():
        variable = self.var_name2attr[name]
        result[name] = getattr(self.fmu, f"get{variable.type}")([variable.valueReference])
    return result


def worker_cofmupy(spec: dict) -> dict:
    """cofmupy Coordinator from a JSON config of the two FMUs; do_step(h) in a loop, timed."""
    from cofmupy import Coordinator
    from cofmupy.wrappers import FmuXHandler

    # cofmupy 1.0.0 pins fmpy 0.3.20; fmpy 0.3.32 (installed here) keeps DefaultExperiment
    # stepSize as a string, and DefaultMaster's np.min over the strings fails.  Make it a float.
    handler_init = FmuXHandler.__init__

    def float_step_size(self, *args, **kwargs):
        handler_init(self, *args, **kwargs)
        if isinstance(self.default_step_size, str):
            self.default_step_size = float(self.default_step_size)

    FmuXHandler.__init__ = float_step_size
    if spec.get("typed_getters"):
        from cofmupy.wrappers import Fmu2Handler

        Fmu2Handler.step = _cofmupy_typed_step
    connections = [
        {"source": {"id": "plant", "variable": name}, "target": [{"id": "controller", "variable": name}]}
        for name in SIGNALS
    ]
    connections.append({"source": {"id": "controller", "variable": "Q1"}, "target": [{"id": "plant", "variable": "Q1"}]})
    config = {
        "fmus": [{"id": "controller", "path": spec["fmus"]["controller"]}, {"id": "plant", "path": spec["fmus"]["plant"]}],
        "connections": connections,
        "cosim_method": "gauss_seidel" if spec["algorithm"] == "gauss-seidel" else "jacobi",
    }
    config_path = Path(spec["tmp"]) / "cofmupy.json"
    config_path.write_text(json.dumps(config, indent=1))
    began = time.perf_counter()
    coordinator = Coordinator()
    coordinator.start(str(config_path))
    # The graph engine puts the loop's two FMUs in one group in set order; fix it.
    coordinator.master.sequence_order = [["controller", "plant"]]
    steps, h = spec["steps"], STEP
    loop_began, cpu_began = time.perf_counter(), time.process_time()
    for _ in range(steps):
        coordinator.do_step(h)
    loop, cpu = time.perf_counter() - loop_began, time.process_time() - cpu_began
    check = coordinator.master.get_outputs()["plant"]["q1"][0]
    return dict(loop=loop, cpu=cpu, steps=steps, total=time.perf_counter() - began, check=float(check),
                threads=_threads())


def _children_cpu(before) -> float:
    """CPU seconds of the child processes waited for since the getrusage() ``before``."""
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def _native_argument(fmu: Path, unzipped: Path) -> tuple[str, dict]:
    """hand_loop.c's "binary.so,guid,resource-uri" for an FMU, and its name -> VR map."""
    from fmpy import extract, read_model_description

    description = read_model_description(fmu, validate=False)
    extract(fmu, unzipdir=unzipped)
    identifier = description.coSimulation.modelIdentifier
    binary = unzipped / "binaries" / "linux64" / f"{identifier}.so"
    if not binary.is_file():
        raise RuntimeError(f"{fmu.name} has no {binary.relative_to(unzipped)}")
    argument = f"{binary},{description.guid},{(unzipped / 'resources').as_uri()}"
    return argument, {v.name: v.valueReference for v in description.modelVariables}


def worker_hand_c(spec: dict) -> dict:
    """benchmarks/native/hand_loop.c (compiled by run.py) on two native FMUs; the
    program times its own loop and prints "loop_seconds plant_q1 loop_cpu_seconds"."""
    import subprocess

    began = time.perf_counter()
    tmp = Path(spec["tmp"])
    controller, c_vrs = _native_argument(Path(spec["fmus"]["controller"]), tmp / "controller")
    plant, p_vrs = _native_argument(Path(spec["fmus"]["plant"]), tmp / "plant")
    command = [spec["program"], str(spec["steps"]), repr(STEP), "1" if spec["algorithm"] == "jacobi" else "0",
               controller, plant, str(len(SIGNALS))]
    command += [str(p_vrs[name]) for name in SIGNALS] + [str(c_vrs[name]) for name in SIGNALS]
    command += [str(c_vrs["Q1"]), str(p_vrs["Q1"])]
    if spec["algorithm"] == "jacobi" and spec["jacobi_set"]:
        command += [str(c_vrs["response_delay"]), "1"]
    completed = subprocess.run(command, capture_output=True, text=True)
    if completed.returncode != 0:
        raise RuntimeError(f"hand_loop exited with {completed.returncode}: {completed.stderr.strip()[-300:]}")
    loop, check, cpu = (float(field) for field in completed.stdout.split())
    return dict(loop=loop, cpu=cpu, steps=spec["steps"], total=time.perf_counter() - began, check=check, threads=1)


def worker_ecos_program(spec: dict) -> dict:
    """The ecos program of the ecospy wheel (``ecos simulate --noParallel --noCsv``);
    the loop time is the one it prints itself at 100 % (ms resolution)."""
    import re
    import subprocess

    command = [spec["program"], "simulate", "--path", spec["ssp"], "--stepSize", repr(STEP),
               "--stopTime", repr(spec["stop_time"]), "--noParallel", "--noCsv"]
    if spec["jacobi_set"]:
        command += ["--parameterSet", "jacobi"]
    usage_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    completed = subprocess.run(command, capture_output=True, text=True, cwd=spec["tmp"])
    total = time.perf_counter() - began
    cpu = _children_cpu(usage_before)
    if completed.returncode != 0:
        raise RuntimeError(f"ecos exited with {completed.returncode}: {completed.stderr.strip()[-300:]}")
    done = re.findall(r"100% complete, simulated ([\d.]+)s in ([\d.]+)s", completed.stdout + completed.stderr)
    if len(done) != 1 or abs(float(done[0][0]) - spec["stop_time"]) > STEP:
        raise RuntimeError(f"no 100 % line for {spec['stop_time']} s in the ecos log: {completed.stdout[-300:]}")
    return dict(loop=float(done[0][1]), cpu=cpu, steps=spec["steps"], total=total, check=None, threads=None)


WORKERS = {
    "ours": worker_ours,
    "hand": worker_hand,
    "hand_c": worker_hand_c,
    "ecos_program": worker_ecos_program,
    "libcosim": worker_libcosim,
    "ecos": worker_ecos,
    "fmpy_ssp": worker_fmpy_ssp,
    "cofmupy": worker_cofmupy,
}


def run_worker(spec: dict) -> None:
    try:
        result = WORKERS[spec["kind"]](spec)
        line = json.dumps({"ok": True, **result})
    except BaseException as error:  # reported to the driver, one line
        import traceback

        traceback.print_exc()
        line = json.dumps({"ok": False, "error": f"{type(error).__name__}: {error}"[:500]})
    sys.stdout.write("\nRESULT " + line + "\n")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    run_worker(json.loads(sys.argv[1]))
