"""Every FMI 2.0 call of the native FMUs in every mode, against the standard's state
machines (FMI 2.0.4, sections 3.2.3 and 4.2.4), each call in a child process of the C
host tests/data/mode_host_fmi2.c, so that a crash is a failing case: an allowed call
succeeds without a log line, a forbidden one returns fmi2Error with exactly one log
line and never crashes.  fmi2Reset restores every start value.

STANDARD below is the standard's table, written from the specification; the glue's
own table (FMI2_CALLS in fmus/native/fmi2_functions.c) must equal it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from fmus.native_build import COMMON_FOLDER, build_native_plant, find_compiler, fmpy_include_dir
from fmus.native_controller import build_native_controller
from tests.helpers import c_compiler

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs")

DATA = Path(__file__).resolve().parent / "data"
ALL = {"instantiated", "initialization", "step", "terminated", "error", "event", "continuous"}
GET = {"initialization", "event", "continuous", "step", "terminated", "error"}
STATES = ALL - {"error"}
BOTH, ME, CS = {"me", "cs"}, {"me"}, {"cs"}
#: call -> (modes it is allowed in, interfaces it belongs to).  The error mode is the
#: one after fmi2Error: values may be read (for debugging), a stored FMU state
#: restored, the instance reset or freed; nothing else.
STANDARD: dict[str, tuple[set[str], set[str]]] = {
    "SetDebugLogging": (ALL, BOTH),
    "FreeInstance": (ALL, BOTH),
    "SetupExperiment": ({"instantiated"}, BOTH),
    "EnterInitializationMode": ({"instantiated"}, BOTH),
    "ExitInitializationMode": ({"initialization"}, BOTH),
    "Terminate": ({"event", "continuous", "step"}, BOTH),
    "Reset": (ALL, BOTH),
    "GetReal": (GET, BOTH),
    "GetInteger": (GET, BOTH),
    "GetBoolean": (GET, BOTH),
    "GetString": (GET, BOTH),
    "SetReal": ({"instantiated", "initialization", "event", "continuous", "step"}, BOTH),
    "SetInteger": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "SetBoolean": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "SetString": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "GetFMUstate": (STATES, BOTH),
    "SetFMUstate": (ALL, BOTH),
    "FreeFMUstate": (ALL, BOTH),
    "SerializedFMUstateSize": (ALL, BOTH),
    "SerializeFMUstate": (ALL, BOTH),
    "DeSerializeFMUstate": (ALL, BOTH),
    "GetDirectionalDerivative": ({"initialization", "event", "continuous", "step", "terminated"}, BOTH),
    "EnterEventMode": ({"event", "continuous"}, ME),
    "NewDiscreteStates": ({"event"}, ME),
    "EnterContinuousTimeMode": ({"event"}, ME),
    "CompletedIntegratorStep": ({"continuous"}, ME),
    "SetTime": ({"event", "continuous"}, ME),
    "SetContinuousStates": ({"continuous"}, ME),
    "GetDerivatives": ({"event", "continuous", "terminated"}, ME),
    "GetEventIndicators": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetContinuousStates": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetNominalsOfContinuousStates": ({"instantiated", "event", "continuous", "terminated"}, ME),
    "SetRealInputDerivatives": ({"instantiated", "initialization", "step"}, CS),
    "GetRealOutputDerivatives": ({"step", "terminated"}, CS),
    "DoStep": ({"step"}, CS),
    "CancelStep": (set(), CS),  # only while a step is pending, and fmi2DoStep never returns fmi2Pending
    "GetStatus": ({"step", "terminated"}, CS),
    "GetRealStatus": ({"step", "terminated"}, CS),
    "GetIntegerStatus": ({"step", "terminated"}, CS),
    "GetBooleanStatus": ({"step", "terminated"}, CS),
    "GetStringStatus": ({"step", "terminated"}, CS),
}
#: The modes the host reaches, per interface (no call of Model Exchange ends in error mode).
REACHED = {"cs": ["instantiated", "initialization", "step", "terminated", "error"],
           "me": ["instantiated", "initialization", "event", "continuous", "terminated"]}
#: (FMU, interface) pairs: the plant offers both, the controller co-simulation only.
INSTANCES = [("ToraPlantNative", "cs"), ("ToraPlantNative", "me"), ("SsgfptControllerNative", "cs")]
_TOKENS = {"INS": "instantiated", "INI": "initialization", "STP": "step", "TRM": "terminated", "ERR": "error",
           "EVT": "event", "CTS": "continuous"}


def glue_table() -> dict[str, tuple[set[str], set[str]]]:
    """FMI2_CALLS of fmi2_functions.c, as STANDARD spells it."""
    source = (COMMON_FOLDER / "fmi2_functions.c").read_text()
    block = re.search(r"#define FMI2_CALLS\(X\)((?:[^\n]*\\\n)*[^\n]*)", source).group(1)
    table = {}
    for name, modes, interfaces in re.findall(r"X\((\w+), ([^,]+), ([^)]+)\)", block):
        tokens = {t.strip() for t in modes.split("|")}
        found = ALL if "ANY" in tokens else {_TOKENS[t] for t in tokens if t != "NONE"}
        table[name] = (found, {t.strip().lower() for t in interfaces.split("|")})
    return table


def test_the_glue_has_the_standards_table():
    assert glue_table() == STANDARD


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("native")
    return {"ToraPlantNative": build_native_plant(out), "SsgfptControllerNative": build_native_controller(out)}


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    binary = tmp_path_factory.mktemp("mode_host") / "mode_host_fmi2"
    command = [*find_compiler(None), "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{fmpy_include_dir()}",
               str(DATA / "mode_host_fmi2.c"), "-o", str(binary), "-ldl"]
    completed = subprocess.run(command, capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    return binary


def test_the_host_makes_every_call_of_the_table(host):
    listed = subprocess.run([str(host), "--calls"], capture_output=True, text=True, check=True).stdout.split()
    assert sorted(listed) == sorted(STANDARD)


@pytest.fixture(scope="module")
def results(fmus, host, tmp_path_factory) -> dict[tuple[str, str], dict[tuple[str, str], list[str]]]:
    """(model, interface) -> (call, mode) -> the host's words for that case."""
    found = {}
    for model, interface in INSTANCES:
        folder = Path(extract(str(fmus[model]), unzipdir=str(tmp_path_factory.mktemp(model))))
        description = read_model_description(str(fmus[model]))
        inputs = [str(v.valueReference) for v in description.modelVariables
                  if v.causality == "input" and v.type == "Real"]
        n_states = len(description.derivatives) if interface == "me" else 0
        completed = subprocess.run(
            [str(host), str(folder / "binaries" / "linux64" / f"{model}.so"), description.guid, interface,
             str(n_states), *inputs], capture_output=True, text=True, timeout=300,
        )
        assert completed.returncode == 0, completed.stderr
        rows = [line.split(" ", 4) for line in completed.stdout.splitlines()]
        found[model, interface] = {(row[0], row[1]): row[2:] for row in rows}
    return found


CASES = [(model, interface, call, mode) for model, interface in INSTANCES for call in STANDARD
         for mode in REACHED[interface]]


@pytest.mark.parametrize("model, interface, call, mode", CASES,
                         ids=[f"{m}-{i}-{c}-{mode}" for m, i, c, mode in CASES])
def test_every_call_in_every_mode(results, model, interface, call, mode):
    row = results[model, interface][call, mode]
    assert row[0] not in ("crash", "exit"), f"fmi2{call} in {mode}: {' '.join(row)}"
    status, lines = int(row[0]), int(row[1])
    message = row[2] if len(row) > 2 else ""
    modes, interfaces = STANDARD[call]
    if mode in modes and interface in interfaces:
        assert status in (0, 1, 2) and lines == 0, f"fmi2{call} in {mode}: status {status}, {message!r}"
    else:
        assert status == 3 and lines == 1, f"fmi2{call} in {mode}: status {status}, {lines} log lines"
        assert f"fmi2{call} must not be called in" in message


def _changed(variable) -> object:
    """A value other than the start value, of the variable's type."""
    if variable.type == "Boolean":
        return variable.start not in ("true", "1", True)
    if variable.type == "Integer":
        return int(variable.start or 0) + 2
    start = float(variable.start or 0.0)
    return start * 1.4 if start else 0.25


@pytest.mark.parametrize("model", ["ToraPlantNative", "SsgfptControllerNative"])
def test_reset_restores_every_start_value(fmus, tmp_path, model):
    description = read_model_description(str(fmus[model]))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmus[model]), unzipdir=str(tmp_path)),
                    modelIdentifier=model, instanceName="reset")
    access = {"Real": (fmu.getReal, fmu.setReal), "Integer": (fmu.getInteger, fmu.setInteger),
              "Boolean": (fmu.getBoolean, fmu.setBoolean)}
    variables = description.modelVariables
    settable = [v for v in variables if v.causality in ("parameter", "input")]

    def read(selection) -> dict[str, object]:
        return {v.name: access[v.type][0]([v.valueReference])[0] for v in selection}

    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fresh = read(variables)
    altered = {v.name: _changed(v) for v in settable}
    for v in settable:
        access[v.type][1]([v.valueReference], [altered[v.name]])
    assert read(settable) == altered  # e.g. M = 7.0 reads 7.0
    try:  # the altered set may be refused; the reset must undo it either way
        fmu.exitInitializationMode()
        for k in range(3):
            fmu.doStep(currentCommunicationPoint=k * 0.001, communicationStepSize=0.001)
    except FMICallException:
        pass
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert read(variables) == fresh
    starts = {v.name: _typed_start(v) for v in settable}
    assert read(settable) == starts
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    fmu.terminate()
    fmu.freeInstance()


def _typed_start(variable) -> object:
    if variable.type == "Boolean":
        return variable.start in ("true", "1", True)
    if variable.type == "Integer":
        return int(variable.start)
    return float(variable.start)
