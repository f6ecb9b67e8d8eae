"""The C stepping kernel (orchestrator/stepper.py, orchestrator/_stepper.c) against the
Python loop of Execution.run_until: the same rows to the bit, the same failures, the
same checkpoints; a quiet fallback without a compiler, a warning when a compiler is
there but the kernel does not build."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from orchestrator import api, session, stepper
from orchestrator.fmu_slave import FmuSlave
from orchestrator.master import Connection, Execution, MasterError, StepFailed
from orchestrator.observers import Recorder
from tests.helpers import plain_pythonfmu, require_c_kernel, spy_on_loops
from tests.paths import DATA


@pytest.fixture(scope="module", autouse=True)
def kernel_builds():
    """Every test here needs the kernel: without a compiler they skip, with one a
    kernel that does not build fails them."""
    require_c_kernel()


@pytest.fixture
def used(monkeypatch):
    """The loops that ran ("kernel", "python"), in order."""
    return spy_on_loops(monkeypatch)


def both(monkeypatch, used, run):
    """run(label) with the Python loop, then with the kernel; checks which one ran."""
    results = {}
    for label, flag in (("python", "1"), ("kernel", "0")):
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", flag)
        used.clear()
        results[label] = run(label)
        assert used and set(used) == {label}
    return results["python"], results["kernel"]


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


class Progress:
    """A progress observer: wants no values (the connected-only rule), hears of every step."""

    wants_values = False

    def __init__(self):
        self.steps = []

    def started(self, columns, types, time, values, total_steps):
        pass

    def stepped(self, step, time, values):
        self.steps.append((step, time))

    def finished(self, error):
        self.error = error


def jacobi_options(algorithm):
    return {"parameter_set": "jacobi"} if algorithm == "jacobi" else {}


# -- the TORA system -------------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_rows_and_csv_are_bit_identical(system_file, tmp_path, monkeypatch, used, algorithm):
    def run(label):
        return api.simulate(system_file, stop_time=6.0, algorithm=algorithm, output=tmp_path / f"{label}.csv",
                            **jacobi_options(algorithm))

    python, kernel = both(monkeypatch, used, run)
    assert len(kernel) == 6001 and list(kernel.columns) == list(python.columns)
    assert list(kernel.dtypes) == list(python.dtypes)
    assert same_bits(python.to_numpy(np.float64), kernel.to_numpy(np.float64))
    assert kernel["controller.active_axis"].nunique() == 3 and kernel["controller.adaptivity_on"].nunique() == 2
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "kernel.csv").read_bytes()


@pytest.fixture(scope="module")
def native_plant(tmp_path_factory):
    from fmus.build import build_model

    return build_model("ToraPlantNative", tmp_path_factory.mktemp("native"), references=False)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_native_plant_rows_and_csv_are_bit_identical(system_file, native_plant, tmp_path, monkeypatch, used,
                                                       algorithm):
    def run(label):
        return api.simulate(system_file, stop_time=6.0, algorithm=algorithm, replace={"plant": native_plant},
                            parameters={"controller.response_delay": int(algorithm == "jacobi")},
                            output=tmp_path / f"{label}.csv")

    python, kernel = both(monkeypatch, used, run)
    assert same_bits(python.to_numpy(np.float64), kernel.to_numpy(np.float64))
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "kernel.csv").read_bytes()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_lean_runs_end_on_the_same_values_and_progress_hears_every_step(system_file, monkeypatch, used, algorithm):
    def run(label):
        progress = Progress()
        with api.prepared_system(system_file, stop_time=2.0, **jacobi_options(algorithm)) as p:
            with api.open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=2.0,
                                    step_size=0.001, algorithm=algorithm, observers=[progress]) as execution:
                execution.initialize()
                execution.run()
                return execution.values.copy(), progress.steps, execution.step_index

    (python_values, python_steps, python_index), (values, steps, index) = both(monkeypatch, used, run)
    assert same_bits(python_values, values)
    assert steps == python_steps == [(k, k * 0.001) for k in range(1, 2001)]
    assert index == python_index == 2000


def test_checkpoints_restore_and_rerun_the_same_with_the_kernel(system_file, monkeypatch, used):
    def run(label):
        recorder = Recorder()
        with api.prepared_system(system_file, stop_time=2.0) as p:
            with api.open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=2.0,
                                    step_size=0.001, observers=[recorder]) as execution:
                execution.initialize()
                execution.run_until(1_000)
                saved = execution.checkpoint()
                execution.run_until(1_500)
                first = recorder.array[1_001:1_501].copy()
                execution.restore(saved)
                execution.step()
                execution.run_until(1_500)
                execution.release(saved)
                return first, recorder.array[1_501:].copy()

    (python_first, python_again), (first, again) = both(monkeypatch, used, run)
    assert same_bits(first, again) and same_bits(python_first, first) and same_bits(python_again, again)


def test_a_slave_that_steps_in_its_own_way_keeps_the_python_loop(system_file, monkeypatch, used):
    class Shifted(FmuSlave):
        def do_step(self, time, step_size):
            super().do_step(time, step_size)

    class Plain(FmuSlave):
        pass

    monkeypatch.delenv("ORCHESTRATOR_PURE_PYTHON", raising=False)
    for cls, loop in ((Shifted, "python"), (Plain, "kernel")):
        monkeypatch.setattr(session, "FmuSlave", cls)
        used.clear()
        api.simulate(system_file, stop_time=0.1)
        assert set(used) == {loop}, cls


def test_an_observer_that_stops_inside_a_chunk(system_file, monkeypatch, used):
    """Observers saw steps 1..700 as with the Python loop; the slaves ran to the chunk's
    end, so going on needs a checkpoint."""

    class StopAt:
        def started(self, *args):
            pass

        def stepped(self, step, time, values):
            if step == 700:
                raise KeyboardInterrupt("stop")

        def finished(self, error):
            pass

    def run(label):
        recorder = Recorder()
        with api.prepared_system(system_file, stop_time=1.0) as p:
            with api.open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=1.0,
                                    step_size=0.001, observers=[recorder, StopAt()]) as execution:
                execution.initialize()
                saved = execution.checkpoint()
                with pytest.raises(KeyboardInterrupt):
                    execution.run()
                rows, index = recorder.array.copy(), execution.step_index
                if label == "kernel":
                    with pytest.raises(MasterError, match="restore a checkpoint"):
                        execution.run_until(1_000)
                execution.restore(saved)
                execution.observers = []
                execution.run_until(1_000)
                return rows, index, execution.values.copy()

    (python_rows, python_index, python_end), (rows, index, end) = both(monkeypatch, used, run)
    assert index == python_index == 700 and len(rows) == 701
    assert same_bits(python_rows, rows) and same_bits(python_end, end)


# -- Integer and Boolean exchange, gathered inputs ---------------------------------------------------


@pytest.fixture(scope="module")
def typed_fmu(built, tmp_path_factory):
    # (``built`` first: our build goes wrong once a pythonfmu FMU is loaded in the process)
    return plain_pythonfmu(DATA / "typed_slave.py", tmp_path_factory.mktemp("typed"))


def typed_rows(fmu, algorithm, observers):
    # Crosswise and out of order: every slave's inputs are gathered, of three types.
    pairs = [("y2", "u1"), ("y1", "u2"), ("n_out", "n_in"), ("b_out", "b_in")]
    connections = [Connection(a, out, b, into) for a, b in (("a", "b"), ("b", "a")) for out, into in pairs]
    slaves = [FmuSlave(fmu, "a"), FmuSlave(fmu, "b")]
    try:
        execution = Execution(slaves, connections, 0.01, algorithm=algorithm, observers=observers)
        execution.setup(20.0)
        execution.initialize()
        execution.run()
        return execution.values.copy()
    finally:
        for slave in slaves:
            slave.free()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("connected_only", [False, True])
def test_integer_and_boolean_values_and_gathered_inputs(typed_fmu, monkeypatch, used, algorithm, connected_only):
    def run(label):
        observer = Progress() if connected_only else Recorder()
        values = typed_rows(typed_fmu, algorithm, [observer])
        return values, (observer.steps if connected_only else observer.array.copy())

    (python_values, python_rows), (values, rows) = both(monkeypatch, used, run)
    assert same_bits(python_values, values)
    if connected_only:
        assert rows == python_rows and len(rows) == 2000
    else:
        assert same_bits(python_rows, rows) and rows.shape == (2001, 9)
        assert len(np.unique(rows[:, 3])) > 3 and len(np.unique(rows[:, 4])) == 2  # a.n_out, a.b_out move


# -- failures --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def faulty_fmu(built, tmp_path_factory):
    return plain_pythonfmu(DATA / "faulty_slave.py", tmp_path_factory.mktemp("faulty"))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("mode, status", [(1, "fmi2Discard"), (2, "fmi2Fatal")])
@pytest.mark.parametrize("record", [True, False])
def test_a_failure_mid_run_raises_the_same_step_failed_after_the_same_rows(
    built, faulty_fmu, monkeypatch, used, algorithm, mode, status, record
):
    """The faulty slave (failing at t = 0.5) drives the plant's torque."""

    def run(label):
        slaves = [FmuSlave(faulty_fmu, "faulty"), FmuSlave(built / "ToraPlant.fmu", "plant")]
        observers = [Recorder()] if record else [Progress()]
        try:
            execution = Execution(slaves, [Connection("faulty", "y", "plant", "Q1")], 0.001, algorithm=algorithm,
                                  observers=observers)
            execution.setup(1.0, {"faulty": {"mode": mode}})
            execution.initialize()
            with pytest.raises(StepFailed) as caught:
                execution.run()
            error = caught.value
            seen = observers[0].array.copy() if record else observers[0].steps
            return ((str(error), error.instance, error.time, error.status, error.detail), seen,
                    execution.step_index, slaves[0]._fatal, execution.values.copy())
        finally:
            for slave in slaves:
                slave.free()

    python, kernel = both(monkeypatch, used, run)
    assert kernel[0] == python[0]
    assert kernel[0][1:4] == ("faulty", 0.5, status)
    assert kernel[2] == python[2] == 500 and kernel[3] == python[3] == (mode == 2)
    if record:
        assert same_bits(python[1], kernel[1]) and len(kernel[1]) == 501
    else:
        assert kernel[1] == python[1] and len(kernel[1]) == 500
        assert same_bits(python[4], kernel[4])


# -- building ----------------------------------------------------------------------------------------------


def test_no_compiler_falls_back_silently_but_for_a_debug_line(system_file, tmp_path, monkeypatch, used, caplog):
    monkeypatch.delenv("ORCHESTRATOR_PURE_PYTHON", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "no-such-c-compiler")
    with caplog.at_level(logging.DEBUG, logger="orchestrator.stepper"):
        assert stepper.library() is None
        fallback = api.simulate(system_file, stop_time=0.5)
    assert set(used) == {"python"}
    assert [r.message for r in caplog.records if r.name == "orchestrator.stepper"] == [
        "C stepping kernel unavailable, using the Python loop: no C compiler for x86_64-linux: 'no-such-c-compiler'"
        " not found; the C stepping kernel needs one (install gcc, or set CC)"
    ]
    assert not (tmp_path / "cache" / "orchestrator").exists()
    monkeypatch.delenv("CC")
    used.clear()
    assert same_bits(api.simulate(system_file, stop_time=0.5).to_numpy(np.float64), fallback.to_numpy(np.float64))
    assert set(used) == {"kernel"}


def test_an_unwritable_cache_or_a_failing_compiler_falls_back_with_a_warning(tmp_path, monkeypatch, caplog):
    """A compiler is there, so a kernel that cannot be built is a fault worth one
    warning each (not the silent debug line of a machine without a compiler)."""
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))
    with caplog.at_level(logging.DEBUG, logger="orchestrator.stepper"):
        assert stepper.library() is None
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
        monkeypatch.setenv("CC", "cc -fno-such-option")
        assert stepper.library() is None and stepper.library() is None
    records = [r for r in caplog.records if r.name == "orchestrator.stepper"]
    assert [r.levelname for r in records] == ["WARNING", "WARNING"]
    assert "file" in records[0].getMessage()
    assert "cc -fno-such-option failed on _stepper.c: " in records[1].getMessage()
    assert "fno-such-option" in stepper.kernel_problem()
    assert list((tmp_path / "cache" / "orchestrator").iterdir()) == []  # no temporary file left


def test_a_kernel_that_does_not_compile_is_a_warning_and_the_run_goes_on_in_python(
    system_file, tmp_path, monkeypatch, used, caplog
):
    """A syntax error planted in a copy of _stepper.c: the compiler's own error line
    appears once in a warning, and runs still work, through the Python loop, with
    the Python loop's results."""
    broken = tmp_path / "_stepper.c"
    text = stepper.SOURCE.read_text()
    assert text.count("#include <math.h>") == 1
    broken.write_text(text.replace("#include <math.h>", "#include <math.h>\nint planted_error(void) { return 1 }"))
    monkeypatch.setattr(stepper, "SOURCE", broken)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("ORCHESTRATOR_PURE_PYTHON", raising=False)
    with caplog.at_level(logging.DEBUG, logger="orchestrator.stepper"):
        first = api.simulate(system_file, stop_time=0.5)
        api.simulate(system_file, stop_time=0.1)
    warnings = [r.getMessage() for r in caplog.records if r.name == "orchestrator.stepper"]
    assert len(warnings) == 1 and caplog.records[0].levelname == "WARNING", warnings
    assert "failed to build or load" in warnings[0] and "_stepper.c" in warnings[0]
    assert "error: expected" in warnings[0], warnings[0]  # the compiler's own message
    assert set(used) == {"python"}
    monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", "1")
    assert same_bits(first.to_numpy(np.float64), api.simulate(system_file, stop_time=0.5).to_numpy(np.float64))


def test_the_library_is_built_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert stepper.library() is not None
    built = sorted((tmp_path / "orchestrator").iterdir())  # the library and the hash recorded at its build
    assert len(built) == 2 and built[0].name.startswith("stepper-") and built[0].suffix == ".so"
    assert built[1].name == built[0].name + ".sha256"
    stepper._load.cache_clear()
    mtime = built[0].stat().st_mtime_ns
    assert stepper.library() is not None
    assert sorted((tmp_path / "orchestrator").iterdir()) == built and built[0].stat().st_mtime_ns == mtime


@pytest.mark.parametrize("decimation, total", [(1, 50), (7, 50), (7, 49), (50, 50)])
def test_a_recorder_keeps_the_same_rows_from_chunks_as_from_single_steps(decimation, total):
    """Recorder.stepped_rows (the C kernel's chunks) keeps exactly the rows stepped would."""
    rng = np.random.default_rng(decimation + total)
    values = rng.normal(size=(total + 1, 3))
    single, chunked = Recorder(decimation), Recorder(decimation)
    for recorder in (single, chunked):
        recorder.started(["a", "b", "c"], ["Real", "Real", "Real"], 0.0, values[0], total)
    for step in range(1, total + 1):
        single.stepped(step, 0.5 + step * 0.001, values[step])
    for start, stop in ((1, 4), (4, 5), (5, 33), (33, total + 1)):
        steps = np.arange(start, stop)
        chunked.stepped_rows(steps, 0.5 + steps * 0.001, values[start:stop])
    assert single.array.tobytes() == chunked.array.tobytes()
    assert chunked.array[-1, 1:].tobytes() == values[total].tobytes()  # the last row always
