"""FMI 3.0 co-simulation FMUs in the master (orchestrator/fmu3_slave.py), alone and
mixed with FMI 2.0 ones: the test probes of tests/fmi3_fmus.py (one C source built as
FMI 3.0 and as FMI 2.0) give the same rows to the bit in every mix, Gauss-Seidel and
Jacobi, through the C kernel and the Python loop; refusals are one line; a step's
terminateSimulation ends the run cleanly; failures name the FMU; checkpoints work."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from orchestrator.fmu3_slave import Fmu3Slave
from orchestrator.fmu_slave import FmuError, FmuRefused, FmuSlave, read_fmu_description
from orchestrator.master import Connection, MasterError, StepFailed
from orchestrator.session import open_execution, open_slave, run_components
from orchestrator.ssp import ComponentSpec, SystemSpec, fmu_connectors, write_ssp
from tests.fmi3_fmus import build_probes
from tests.helpers import require_c_kernel, spy_on_loops


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    return build_probes(tmp_path_factory.mktemp("probes"))


@pytest.fixture
def used(monkeypatch):
    require_c_kernel()
    return spy_on_loops(monkeypatch)


def both(monkeypatch, used, run):
    """run() with the Python loop, then with the C kernel (checking which one ran)."""
    results = []
    for label, flag in (("python", "1"), ("kernel", "0")):
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", flag)
        used.clear()
        results.append(run())
        assert used and set(used) == {label}
    return results


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


#: a feeds b (Float64, Int32, Boolean); b's integrator feeds a back: a loop with state.
CONNECTIONS = [Connection("a", "y", "b", "u"), Connection("b", "x", "a", "u"), Connection("a", "count", "b", "n"),
               Connection("a", "flag_out", "b", "flag")]
START = {"a": {"k": -0.75, "bias": 1.0, "flag": True, "n": 3}, "b": {"k": 1.5}}


def run_pair(probes, first: str, second: str, algorithm: str, start=None, stop: float = 2.0, **options):
    components = [("a", probes[first]), ("b", probes[second])]
    values = {name: dict(v) for name, v in (start or START).items()}
    values["b"].setdefault("u", 0.0)
    values["a"].setdefault("u", 1.0)
    return run_components(components, CONNECTIONS, values, start_time=0.0, stop_time=stop, step_size=0.01,
                          algorithm=algorithm, **options)


# -- the FMUs themselves -----------------------------------------------------------------------------


def test_the_valid_probes_pass_fmpy_validate(probes):
    from fmpy.validation import validate_fmu

    for name in ("Probe3", "Probe3NoState", "Probe2"):
        assert validate_fmu(str(probes[name])) == [], name


def test_an_fmi3_fmu_gets_the_fmi3_slave_with_fmi2_exchange_types(probes):
    assert read_fmu_description(probes["Probe3"]).fmiVersion == "3.0"
    slave = open_slave(probes["Probe3"], "b")
    try:
        assert type(slave) is Fmu3Slave
        assert slave.output_names == ["y", "x", "count", "flag_out"]
        assert [slave.variable_type(n) for n in slave.output_names] == ["Real", "Real", "Integer", "Boolean"]
        assert slave.declared_type("count") == "Int32"
    finally:
        slave.free()
    assert type(open_slave(probes["Probe2"], "a")) is FmuSlave


# -- results: every mix the same, both loops, both algorithms ---------------------------------------


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmi3_alone_and_mixed_give_the_fmi2_rows_to_the_bit(probes, monkeypatch, used, algorithm):
    reference = None
    for first, second in (("Probe2", "Probe2"), ("Probe3", "Probe3"), ("Probe2", "Probe3"), ("Probe3", "Probe2"),
                          ("Probe3CsOnly", "Probe2")):
        python, kernel = both(monkeypatch, used, lambda f=first, s=second: run_pair(probes, f, s, algorithm))
        assert list(python.columns) == list(kernel.columns)
        assert same_bits(python.to_numpy(), kernel.to_numpy()), (first, second)
        if reference is None:
            reference = python
            # the loop did something: the integrator moved, counters counted, flags flipped
            assert reference["b.x"].iloc[-1] != 0.0 and reference["b.count"].iloc[-1] > 200
            assert set(reference["a.flag_out"]) == {0} and set(reference["b.flag_out"]) == {1}
        assert list(python.columns) == list(reference.columns)
        assert same_bits(python.to_numpy(), reference.to_numpy()), (first, second)


def test_lean_runs_end_on_the_same_values(probes, monkeypatch, used):
    def run():
        components = [("a", probes["Probe2"]), ("b", probes["Probe3"])]
        values = {"a": dict(START["a"], u=1.0), "b": dict(START["b"])}
        with open_execution(components, CONNECTIONS, values, start_time=0.0, stop_time=1.0, step_size=0.01) as ex:
            ex.initialize()
            ex.run()
            return ex.values.copy()

    python, kernel = both(monkeypatch, used, run)
    assert same_bits(python, kernel) and python[5] != 0.0  # b.x


# -- refusals -------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, words", [
    ("Probe3Clocked", "with clocks ('u' and 2 more); clocks need event mode"),
    ("Probe3Scheduled", "with ScheduledExecution only"),
    ("Probe3ModelExchange", "with ModelExchange only"),
])
def test_fmi3_fmus_this_master_cannot_run_are_refused_in_one_line(probes, name, words):
    with pytest.raises(FmuError) as caught:
        read_fmu_description(probes[name])
    message = str(caught.value)
    assert words in message and str(probes[name]) in message and "\n" not in message


def test_the_cli_refuses_a_clocked_fmi3_plant_with_exit_2(probes, system_file):
    completed = subprocess.run(
        [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system_file), "--plant",
         str(probes["Probe3Clocked"]), "--stop-time", "0.1", "--no-progress"],
        capture_output=True, text=True, timeout=300)
    assert completed.returncode == 2, completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "clocks need event mode" in lines[0]


def test_a_type_mismatch_across_versions_names_both_types(probes):
    wrong = [Connection("a", "count", "b", "u")]
    with pytest.raises(MasterError, match=r"type mismatch, Integer -> Float64 \(Real/Float64"):
        run_components([("a", probes["Probe2"]), ("b", probes["Probe3"])], wrong, {}, start_time=0.0,
                       stop_time=0.1, step_size=0.01)
    wrong = [Connection("b", "flag_out", "a", "n")]
    with pytest.raises(MasterError, match=r"type mismatch, Boolean -> Integer"):
        run_components([("a", probes["Probe2"]), ("b", probes["Probe3"])], wrong, {}, start_time=0.0,
                       stop_time=0.1, step_size=0.01)


def test_start_values_are_checked_against_the_fmi3_types(probes):
    for values, words in (({"n": 2**31}, "outside the Int32 range"), ({"flag": "maybe"}, "is not a Boolean"),
                          ({"k": "abc"}, "is not a number"), ({"y": 1.0}, "causality output cannot be set")):
        with pytest.raises(MasterError, match=words):
            run_components([("b", probes["Probe3"])], [], {"b": values}, start_time=0.0, stop_time=0.1,
                           step_size=0.01)


def test_a_refused_initialization_names_the_fmu_and_its_message(probes):
    with pytest.raises(FmuRefused, match=r"b: fmi3ExitInitializationMode returned fmi3Error: k must be finite"):
        run_components([("b", probes["Probe3"])], [], {"b": {"k": math.nan}}, start_time=0.0, stop_time=0.1,
                       step_size=0.01)


# -- the end of a run: terminateSimulation, failures ------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("asking", ["a", "b"])  # a steps first: b must still make that step
def test_terminate_simulation_ends_the_run_cleanly_after_that_step(probes, monkeypatch, used, algorithm, asking,
                                                                    caplog):
    start = {name: dict(values) for name, values in START.items()}
    start[asking]["terminate_at"] = 0.5
    pair = ("Probe2", "Probe3") if asking == "b" else ("Probe3", "Probe2")

    def run():
        caplog.clear()
        frame = run_pair(probes, *pair, algorithm, start=start)
        return frame, [r.getMessage() for r in caplog.records if r.name == "orchestrator.session"]

    (python, said), (kernel, kernel_said) = both(monkeypatch, used, run)
    assert same_bits(python.to_numpy(), kernel.to_numpy())
    assert python["time"].iloc[-1] == pytest.approx(0.5) and len(python) == 51
    assert python.attrs["ended_by"] == kernel.attrs["ended_by"] == \
        f"{asking} asked to end the simulation at t = 0.5 (terminateSimulation)"
    assert said == kernel_said and len(said) == 1
    assert said[0].startswith(f"{asking} asked to end the simulation at t = 0.5")
    full = run_pair(probes, *pair, algorithm)
    assert same_bits(python.to_numpy(), full.to_numpy()[:51])  # the rows it has are the full run's


@pytest.mark.parametrize("parameter, status, words", [
    ("fail_at", "fmi3Error", "fmi3DoStep: the step to t = 0.5 fails as fail_at = 0.5 asks"),
    ("event_at", "eventHandlingNeeded", "the FMU needs event handling, which this master does not offer"),
    ("early_at", "earlyReturn", "returned early (earlyReturn)"),
])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_failing_step_names_the_fmu_the_same_way_in_both_loops(probes, monkeypatch, used, algorithm, parameter,
                                                                  status, words):
    start = {"a": dict(START["a"]), "b": dict(START["b"], **{parameter: 0.5})}

    def run():
        rows = []

        class Rows:
            def started(self, columns, types, time, values, total_steps):
                pass

            def stepped(self, step, time, values):
                rows.append(values.copy())

            def finished(self, error):
                pass

        with pytest.raises(StepFailed) as caught:
            run_pair(probes, "Probe2", "Probe3", algorithm, start=start, observers=[Rows()])
        return str(caught.value), np.array(rows)

    (message, rows), (kernel_message, kernel_rows) = both(monkeypatch, used, run)
    assert message == kernel_message
    assert message.startswith(f"b returned {status} at t = 0.49") and words in message
    assert len(rows) == 49 and same_bits(rows, kernel_rows)


def mixed_system(probes, tmp_path, terminate_at: float):
    """An SSP with an FMI 2.0 and an FMI 3.0 component side by side."""
    return write_ssp(tmp_path / "mixed.ssp", SystemSpec("mixed", [
        ComponentSpec("a", probes["Probe2"], dict(START["a"], u=1.0),
                      fmu_connectors(read_fmu_description(probes["Probe2"]).modelVariables, ["u"])),
        ComponentSpec("b", probes["Probe3"], dict(START["b"], terminate_at=terminate_at),
                      fmu_connectors(read_fmu_description(probes["Probe3"]).modelVariables, ["u", "n", "flag"])),
    ], CONNECTIONS, step_size=0.01, stop_time=1.0))


def test_the_application_reads_the_parameters_of_an_fmi3_component(probes, tmp_path):
    from orchestrator.tora.provenance import resolved_parameters

    values = resolved_parameters(mixed_system(probes, tmp_path, 0.25), {"b.bias": "0.5"})
    assert values["b"]["k"] == 1.5 and values["b"]["terminate_at"] == 0.25 and values["b"]["fail_at"] == -1.0
    assert values["a"]["k"] == -0.75 and isinstance(values["b"]["early_at"], float)


def test_the_cli_ends_cleanly_on_terminate_simulation_with_one_line(probes, tmp_path):
    ssp = mixed_system(probes, tmp_path, 0.25)
    output = tmp_path / "out.csv"
    completed = subprocess.run(
        [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(ssp), "--output", str(output),
         "--no-progress"], capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr.strip().splitlines() == [
        "WARNING b asked to end the simulation at t = 0.25 (terminateSimulation); the run stops there, rows up"
        " to it are kept"]
    lines = output.read_text().splitlines()
    assert lines[0].startswith('"time","a.y","a.x","a.count","a.flag_out","b.y","b.x"')
    assert len(lines) == 1 + 26 and lines[-1].startswith("0.25,")


# -- FMU state --------------------------------------------------------------------------------------


def test_checkpoint_restore_and_serialized_state_with_fmi3(probes, monkeypatch, used):
    def run():
        components = [("a", probes["Probe2"]), ("b", probes["Probe3"])]
        values = {"a": dict(START["a"], u=1.0), "b": dict(START["b"])}
        with open_execution(components, CONNECTIONS, values, start_time=0.0, stop_time=1.0, step_size=0.01) as ex:
            ex.initialize()
            ex.run_until(40)
            saved = ex.checkpoint()
            ex.run_until(100)
            first = ex.values.copy()
            ex.restore(saved)
            ex.run_until(100)
            again = ex.values.copy()
            b = ex.slaves[1]
            data = b.serialize_state(saved.states[1])
            state = b.deserialize_state(data)
            b.set_state(state)
            b.free_state(state)
            ex.release(saved)
            return first, again, len(data)

    (first, again, size), (kernel_first, kernel_again, _) = both(monkeypatch, used, run)
    assert same_bits(first, again) and same_bits(first, kernel_first) and same_bits(again, kernel_again)
    assert size > 0


def test_an_fmi3_fmu_without_state_support_refuses_a_checkpoint(probes):
    with open_execution([("b", probes["Probe3NoState"])], [], {}, start_time=0.0, stop_time=1.0,
                        step_size=0.01) as ex:
        ex.initialize()
        with pytest.raises(MasterError, match="b: Probe3NoState.fmu cannot get and set its FMU state"):
            ex.checkpoint()


def test_an_fmi3_controller_replaces_the_fmi2_one_through_the_cli_with_re_routed_connections(
        probes, system_file, tmp_path):
    """The tora application's --controller with an FMI 3.0 FMU of other names: Q1 = k * q1."""
    from orchestrator.tora.system import SIGNALS

    output = tmp_path / "p.csv"
    command = [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system_file), "--controller",
               str(probes["Probe3"]), "--connect", "plant.q1=controller.u", "--connect", "controller.y=plant.Q1",
               "--set", "controller.k=-40", "--set", "plant.q1_0=0.1", "--stop-time", "0.2", "--output", str(output), "--no-progress"]
    for signal in SIGNALS:
        command += ["--unconnected", f"controller.{signal}"]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    import pandas as pd

    frame = pd.read_csv(output)
    assert len(frame) == 201 and frame["controller.count"].iloc[-1] == 200
    q1, torque = frame["plant.q1"].to_numpy(), frame["controller.y"].to_numpy()
    assert np.abs(q1).max() > 0.0
    # the controller steps first (Gauss-Seidel in the system's order): its output is -40
    # times the q1 of the row before (at t = 0: of the initial values)
    assert same_bits(torque[1:], -40.0 * q1[:-1]) and torque[0] == -40.0 * q1[0] == -4.0


@pytest.mark.parametrize("how", ["a failed step", "an exception in the block", "a normal end"])
def test_fmi3_terminate_and_free_instance_on_every_path(probes, how):
    calls = []
    start = {"b": {"fail_at": 0.05}} if how == "a failed step" else {}
    try:
        with open_execution([("b", probes["Probe3"])], [], start, start_time=0.0, stop_time=0.1,
                            step_size=0.01) as ex:
            fmu = ex.slaves[0].fmu
            for name in ("fmi3Terminate", "fmi3FreeInstance"):
                original = getattr(fmu, name)
                setattr(fmu, name, lambda *args, name=name, original=original: (calls.append(name), original(*args))[1])
            ex.initialize()
            if how == "an exception in the block":
                raise KeyboardInterrupt
            ex.run()
            ex.terminate()
    except (StepFailed, KeyboardInterrupt):
        pass
    assert calls == ["fmi3Terminate", "fmi3FreeInstance"]


def test_after_terminate_simulation_the_execution_refuses_to_step_until_a_restore(probes):
    with open_execution([("b", probes["Probe3"])], [], {"b": {"terminate_at": 0.3, "u": 1.0}}, start_time=0.0,
                        stop_time=1.0, step_size=0.01) as ex:
        ex.initialize()
        saved = ex.checkpoint()
        ex.run()  # ends cleanly: no exception
        assert ex.step_index == 30 and str(ex.ended_by).startswith("b asked to end the simulation at t = 0.3")
        with pytest.raises(MasterError, match="the run ended: b asked to end the simulation at t = 0.3"):
            ex.run_until(40)
        ex.restore(saved)
        assert ex.ended_by is None
        ex.run_until(20)
        assert ex.values[ex.columns.index("b.x")] == pytest.approx(0.2)


def test_a_binary_without_the_other_interfaces_functions_loads_and_one_without_do_step_is_refused(probes, tmp_path):
    slave = open_slave(probes["Probe3CsOnly"], "b")
    try:
        assert "fmi3EnterContinuousTimeMode" in slave.fmu.missing_functions
        assert "fmi3DoStep" not in slave.fmu.missing_functions
    finally:
        slave.free()
    # a library with none of the FMI functions: fmi3DoStep and the others it needs are missing
    from fmpy import platform_tuple, sharedLibraryExtension

    from fmus.toolkit.native_build import find_compiler
    from tests.fmi3_fmus import _zip, fmi3_description

    binary = tmp_path / f"empty{sharedLibraryExtension}"
    source = tmp_path / "empty.c"
    source.write_text("int probe_nothing(void) { return 0; }\n")
    subprocess.run([*find_compiler(None), "-shared", "-fPIC", "-o", str(binary), str(source)], check=True)
    fmu = _zip(tmp_path / "Hollow.fmu", fmi3_description("Hollow"), binary,
               f"binaries/{platform_tuple}/Hollow{sharedLibraryExtension}")
    with pytest.raises(FmuError, match=r"Hollow.fmu: cannot load its binary for this platform \(.*fmi3"):
        open_slave(fmu, "b")
