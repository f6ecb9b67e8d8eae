"""No sequence of public API calls crashes the host.

Each adversarial sequence runs in a child process, so that a regression shows as a
failed test (exit -11, -7, ...) instead of ending the test session."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from orchestrator.ssp import ComponentSpec, SystemSpec, write_ssp
from tests.helpers import pythonfmu_build
from tests.paths import DATA

ENGINES = {"C kernel": "0", "Python loop": "1"}


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory) -> Path:
    return pythonfmu_build(DATA / "faulty_slave.py", tmp_path_factory.mktemp("faulty"))


def _child(script: str, *arguments: object, pure: str = "0") -> dict:
    """Run ``script`` in a fresh interpreter; it prints one JSON object as its last line."""
    import os

    completed = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script), *map(str, arguments)],
        capture_output=True, text=True, timeout=120, env=os.environ | {"ORCHESTRATOR_PURE_PYTHON": pure},
    )
    assert completed.returncode == 0, f"exit {completed.returncode}: {completed.stderr[-2000:]}"
    return json.loads(completed.stdout.strip().splitlines()[-1])


PRELUDE = """
import json, sys
from pathlib import Path
from orchestrator.master import Execution, MasterError, StepFailed
from orchestrator.fmu_slave import FmuSlave
from orchestrator.tora.system import closed_loop_connections

def outcome(call):
    try:
        call()
    except (MasterError, StepFailed) as error:
        return type(error).__name__ + ": " + str(error)
    except Exception as error:
        return "UNEXPECTED " + type(error).__name__ + ": " + str(error)
    return "no error"
"""

FATAL_SET = PRELUDE + """
built = Path(sys.argv[1])
slaves = [FmuSlave(built / "SsgfptController.fmu", "controller"), FmuSlave(built / "ToraPlant.fmu", "plant")]
execution = Execution(slaves, closed_loop_connections(), 0.001)
execution.setup(1.0)
execution.initialize()
execution.run_until(100)          # the kernel (if any) is built and cached
plant = slaves[1]
results = {"set": outcome(lambda: plant.set_values({"rtol": -1.0}))}   # refused with fmi2Fatal
results["run_until"] = outcome(lambda: execution.run_until(200))
results["step_index"] = execution.step_index
for name, call in {
    "read_outputs": plant.read_outputs, "write_inputs": plant.write_inputs,
    "do_step": lambda: plant.do_step(0.1, 0.001), "get_state": plant.get_state,
    "set_state": lambda: plant.set_state(None), "set_values": lambda: plant.set_values({"rtol": 1e-8}),
    "terminate": plant.terminate, "checkpoint": execution.checkpoint,
}.items():
    results[name] = outcome(call)
for slave in slaves:
    slave.free()
print(json.dumps(results))
"""


@pytest.mark.parametrize("engine", ENGINES)
def test_after_fmi2fatal_the_instance_is_never_called_again(built, engine):
    results = _child(FATAL_SET, built, pure=ENGINES[engine])
    assert "fmi2Fatal" in results["set"]
    assert results["run_until"].startswith("StepFailed: plant returned fmi2Fatal"), results["run_until"]
    assert results["step_index"] == 100  # no step was made after the fatal set
    for name in ("read_outputs", "write_inputs", "do_step", "get_state", "set_state", "set_values", "terminate",
                 "checkpoint"):
        assert results[name].startswith("StepFailed: plant returned fmi2Fatal"), (name, results[name])
        assert "may not be called again" in results[name]


CLOSED = PRELUDE + """
from orchestrator.session import open_execution
from orchestrator.tora.system import closed_loop_connections
built = Path(sys.argv[1])
components = [("controller", built / "SsgfptController.fmu"), ("plant", built / "ToraPlant.fmu")]
with open_execution(components, closed_loop_connections(), {}, start_time=0.0, stop_time=1.0,
                    step_size=0.001) as execution:
    execution.initialize()
    execution.run_until(10)
    saved = execution.checkpoint()
    execution.run_until(20)
    other = execution.checkpoint()
    execution.release(other)
    results = {"restore released": outcome(lambda: execution.restore(other)),
               "release twice": outcome(lambda: execution.release(other))}
    execution.restore(saved)
    results["after restore"] = execution.step_index
results.update({name: outcome(call) for name, call in {
    "run_until": lambda: execution.run_until(30), "step": execution.step, "run": execution.run,
    "checkpoint": execution.checkpoint, "restore": lambda: execution.restore(saved),
    "initialize": execution.initialize, "terminate": execution.terminate,
    "slave read_outputs": execution.slaves[1].read_outputs,
    "slave do_step": lambda: execution.slaves[1].do_step(0.0, 0.001),
}.items()})
print(json.dumps(results))
"""


@pytest.mark.parametrize("engine", ENGINES)
def test_a_closed_execution_and_a_released_checkpoint_raise(built, engine):
    results = _child(CLOSED, built, pure=ENGINES[engine])
    assert results["restore released"].startswith("MasterError: the checkpoint of step 20 was released")
    assert results["release twice"].startswith("MasterError: the checkpoint of step 20 was released")
    assert results["after restore"] == 10
    for name in ("run_until", "step", "run", "checkpoint", "restore", "initialize", "terminate"):
        assert results[name].startswith("MasterError: this Execution is closed"), (name, results[name])
    for name in ("slave read_outputs", "slave do_step"):
        assert results[name].startswith("MasterError: plant:") and "was freed" in results[name], results[name]


FAILED_STEP = PRELUDE + """
plant_fmu = Path(sys.argv[1])
slaves = [FmuSlave(plant_fmu, "plant")]
execution = Execution(slaves, [], 0.001)
execution.setup(1.0)
execution.initialize()
execution.run_until(200)
saved = execution.checkpoint()
slaves[0].set_values({"Q1": float("nan")})   # the next step fails with fmi2Error
results = {"first": outcome(lambda: execution.run_until(1000)), "at": execution.step_index}
results["again"] = outcome(lambda: execution.run_until(1000))
results["step"] = outcome(execution.step)
results["checkpoint"] = outcome(execution.checkpoint)
results["at again"] = execution.step_index
execution.restore(saved)
slaves[0].set_values({"Q1": 0.0})
results["restored"] = execution.step_index
results["after restore"] = outcome(lambda: execution.run_until(250))
results["at last"] = execution.step_index
for slave in slaves:
    slave.free()
print(json.dumps(results))
"""


@pytest.mark.parametrize("engine", ENGINES)
def test_a_failed_step_refuses_further_steps_until_a_restore(built, engine):
    results = _child(FAILED_STEP, built / "ToraPlant.fmu", pure=ENGINES[engine])
    assert results["first"].startswith("StepFailed: plant returned fmi2Error at t = 0.2"), results["first"]
    assert results["at"] == 200
    for name in ("again", "step"):
        assert results[name].startswith("MasterError: the run failed at t = 0.2"), (name, results[name])
    assert results["checkpoint"].startswith("MasterError: no checkpoint of a failed run")
    assert results["at again"] == 200  # nothing was stepped again
    assert results["restored"] == 200 and results["after restore"] == "no error" and results["at last"] == 250


def test_a_checkpoint_of_another_execution_is_refused(built, tmp_path):
    script = PRELUDE + """
built = Path(sys.argv[1])
def execution():
    slaves = [FmuSlave(built / "ToraPlant.fmu", "plant")]
    e = Execution(slaves, [], 0.001)
    e.setup(1.0)
    e.initialize()
    return e
a, b = execution(), execution()
saved = a.checkpoint()
print(json.dumps({"restore": outcome(lambda: b.restore(saved))}))
"""
    results = _child(script, built)
    assert results["restore"].startswith("MasterError: the checkpoint of step 0 belongs to another Execution")


def test_a_system_written_with_the_faulty_fmu_still_runs_from_the_cli(faulty_fmu, tmp_path):
    """A fatal failure mid-run through the CLI: exit 1 and one line, no crash at exit."""
    system = write_ssp(tmp_path / "F.ssp", SystemSpec("F", [ComponentSpec("faulty", faulty_fmu)], [], step_size=0.01))
    completed = subprocess.run(
        [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system), "--stop-time", "1",
         "--set", "faulty.mode=2", "--output", str(tmp_path / "f.csv")],
        capture_output=True, text=True, timeout=120,
    )
    assert completed.returncode == 1, completed.stderr
    assert "faulty returned fmi2Fatal at t = 0.5" in completed.stderr and "Traceback" not in completed.stderr
