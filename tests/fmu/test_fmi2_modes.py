"""Every FMI 2.0 co-simulation call in every mode, against the standard's state machine
(FMI 2.0.4, section 4.2.4, the table of allowed calls), for each pythonfmu FMU: an
allowed call succeeds, a forbidden one returns fmi2Error after exactly one message
(with a category) and never a crash.  The calls run in a child process
(tests/data/fmi2_mode_calls.py), so a crash fails a test instead of killing pytest.

The table is the one written from the standard for the native FMUs, not the loader shim's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import pytest

from tests.fmi_standard import STANDARD
from tests.paths import DATA

PYTHONFMU_MODELS = ["ToraPlant", "SsgfptController", "CompromiseController", "ToraSensor"]
MODES = ["instantiated", "initialization", "step", "terminated", "error"]
#: Where the standard allows each co-simulation call (the table of tests/fmu/test_native_modes.py,
#: written from the specification), in the modes a synchronous slave reaches: no step in
#: progress, and a failed step is fmi2Error, so "step failed" does not occur.
ALLOWED = {call: modes & set(MODES) for call, (modes, interfaces) in STANDARD.items() if "cs" in interfaces}
CALLS = ["SetDebugLogging", "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "Terminate", "Reset",
         "GetReal", "GetInteger", "GetBoolean", "GetString", "SetReal", "SetInteger", "SetBoolean", "SetString",
         "GetFMUstate", "SetFMUstate", "FreeFMUstate", "SerializedFMUstateSize", "GetDirectionalDerivative",
         "SetRealInputDerivatives", "GetRealOutputDerivatives", "DoStep", "CancelStep", "GetStatus", "GetRealStatus",
         "FreeInstance"]
#: Allowed by the mode, but the FMUs declare no such capability (no directional
#: derivatives, canInterpolateInputs="false", maxOutputDerivativeOrder 0) and no step is
#: ever pending: an error with one message, like a forbidden call.
UNSUPPORTED = {"GetDirectionalDerivative", "SetRealInputDerivatives", "GetRealOutputDerivatives", "GetStatus"}


@pytest.fixture(scope="module", params=PYTHONFMU_MODELS)
def outcomes(request, built, tmp_path_factory) -> tuple[str, dict[tuple[str, str], dict]]:
    model = request.param
    folder = tmp_path_factory.mktemp(f"modes-{model}")
    with zipfile.ZipFile(built / f"{model}.fmu") as archive:
        archive.extractall(folder)
    completed = subprocess.run([sys.executable, str(DATA / "fmi2_mode_calls.py"), str(folder), *MODES],
                               env=dict(os.environ, TORA_COSIM_FMU_STDERR="0"), capture_output=True, text=True,
                               timeout=600)
    assert completed.returncode == 0, completed.stderr[-3000:]  # a signal is a negative code
    results = {}
    for line in completed.stdout.splitlines():
        entry = json.loads(line)
        results[entry["mode"], entry["call"]] = entry
    assert set(results) == {(mode, call) for mode in MODES for call in CALLS}, "a call is missing"
    return model, results


@pytest.mark.parametrize("mode", MODES)
def test_each_call_is_answered_as_the_standard_says_in_each_mode(outcomes, mode):
    model, results = outcomes
    wrong = []
    for call in CALLS:
        allowed, entry = ALLOWED[call], results[mode, call]
        messages = entry["messages"]
        if call == "FreeInstance":
            ok = entry["status"] is None or entry["status"] >= 0
        elif mode in allowed and call not in UNSUPPORTED:
            ok = entry["status"] in (0, 1) and all(status < 3 for status, _, _ in messages)
        else:
            ok = (entry["status"] == 3 and len(messages) == 1 and messages[0][0] == 3
                  and messages[0][1] == "logStatusError" and messages[0][2].startswith("probe: fmi2"))
            if mode not in allowed:
                ok = ok and f"fmi2{call} must not be called in" in messages[0][2]
        if not ok:
            wrong.append((call, entry["status"], messages))
    assert not wrong, f"{model} in {mode}: {wrong}"


def _bits(values: dict[str, float]) -> dict[str, str]:
    """Values compared to the last bit (a NaN equal to itself)."""
    return {name: float(value).hex() for name, value in values.items()}


def _all_reals(slave, description) -> dict[str, float]:
    variables = [v for v in description.modelVariables if v.type == "Real"]
    values = slave.getReal([v.valueReference for v in variables])
    return {v.name: value for v, value in zip(variables, values)}


@pytest.mark.parametrize("model", PYTHONFMU_MODELS)
def test_reset_restores_every_start_value(built, tmp_path, model):
    """Parameters changed and steps taken, then fmi2Reset: in initialization mode every
    Real reads what a fresh instance reads."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = built / f"{model}.fmu"
    description = read_model_description(path)
    folder = extract(path, unzipdir=tmp_path / "fmu")

    def slave():
        instance = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName=model)
        instance.instantiate()
        return instance

    def initialization_values(instance) -> dict[str, float]:
        instance.setupExperiment(startTime=0.0)
        instance.enterInitializationMode()
        return _all_reals(instance, description)

    fresh = slave()
    expected = initialization_values(fresh)
    fresh.freeInstance()

    changed = slave()
    parameters = [v for v in description.modelVariables if v.type == "Real" and v.causality == "parameter"]
    assert parameters
    changed.setReal([v.valueReference for v in parameters],
                    [float(v.start) * 1.01 if float(v.start) != 0.0 else 0.01 for v in parameters])
    changed.setupExperiment(startTime=0.0)
    changed.enterInitializationMode()
    changed.exitInitializationMode()
    for k in range(5):
        changed.doStep(currentCommunicationPoint=k * 0.001, communicationStepSize=0.001)
    moved = _all_reals(changed, description)
    assert any(moved[v.name] != expected[v.name] for v in parameters)
    changed.reset()
    assert _bits(initialization_values(changed)) == _bits(expected)
    changed.freeInstance()
