"""ToraSensor.fmu (pythonfmu) and ToraSensorNative.fmu (C), built into temporary
folders and driven through fmpy: the identity, direct feedthrough (outputs follow the
inputs set at a point without a step; the step commits), the same stream in both FMUs
and after an FMU state restore, refusals with one log line, fmpy validate."""

from __future__ import annotations

import ctypes
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Error
from fmpy.validation import validate_fmu

from fmus.build import build_model
from tests.helpers import c_compiler
from tests.sensor_model import NAMES, Sensor, SensorParameters, run_sensor

# Only a machine without a compiler skips; with one, a failing compile fails the tests.
pytestmark = [pytest.mark.integration, pytest.mark.fmu_build,
              pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build ToraSensorNative.fmu")]

INPUTS = list(NAMES)
OUTPUTS = [f"{name}_measured" for name in NAMES]
PYTHON, NATIVE = "ToraSensor", "ToraSensorNative"
NOISY = dict(seed=7, sigma_q1=1e-3, sigma_dq2=0.01, sigma_ddq1=0.5, sigma_ddq3=0.1, bias_q3=0.002, quantum_q2=1e-4,
             quantum_ddq1=0.01, delay_dq1=3, delay_ddq2=1, tau_ddq2=0.01, tau_q1=0.005, bias_ddq2=-0.3)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("sensor")
    return {PYTHON: build_model(PYTHON, out), NATIVE: build_model(NATIVE, out)}


@pytest.fixture(scope="module")
def unzipped(fmus, tmp_path_factory) -> dict[str, Path]:
    return {name: Path(extract(str(path), unzipdir=str(tmp_path_factory.mktemp(name)))) for name, path in fmus.items()}


class Sensing:
    """One sensor instance under fmpy, with its log lines kept."""

    def __init__(self, fmu: Path, folder: Path, name: str = "sensor") -> None:
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=str(folder),
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.input_refs = [self.variables[n].valueReference for n in INPUTS]
        self.output_refs = [self.variables[n].valueReference for n in OUTPUTS]
        self.n = 0

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((status, message.decode("utf-8", "replace") if message else ""))

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status >= fmi2Error]

    def set_parameters(self, **values) -> None:
        for name, value in values.items():
            if self.variables[name].type == "Integer":
                self.fmu.setInteger([self.variables[name].valueReference], [int(value)])
            else:
                self.fmu.setReal([self.variables[name].valueReference], [float(value)])

    def initialize(self, **values) -> None:
        self.fmu.enterInitializationMode()
        self.set_parameters(**values)
        self.fmu.exitInitializationMode()

    def read(self, x) -> list[float]:
        self.fmu.setReal(self.input_refs, list(x))
        return self.fmu.getReal(self.output_refs)

    def step(self, h: float = 0.001) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.n * h, communicationStepSize=h)
        self.n += 1

    def run(self, rows, h: float = 0.001) -> list[list[float]]:
        out = []
        for x in rows:
            out.append(self.read(x))
            self.step(h)
        return out

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture
def sensing(fmus, unzipped):
    made = []

    def make(model: str, name: str = "sensor") -> Sensing:
        made.append(Sensing(fmus[model], unzipped[model], name))
        return made[-1]

    yield make
    for s in made:
        if not s.errors():  # no call after an error or fmi2Fatal, not even a free
            s.free()


def bits(rows) -> list[list[int]]:
    return [[struct.unpack("<Q", struct.pack("<d", v))[0] for v in row] for row in rows]


def signal_rows(count: int, seed: int = 0) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    t = np.arange(count) * 0.001
    return [[math.sin(3.0 * s) + 0.01 * r for r in rng.normal(size=len(INPUTS))] for s in t]


def model_rows(rows, values, h: float = 0.001) -> list[list[float]]:
    return run_sensor(Sensor(SensorParameters(**values)), rows, h)


@pytest.fixture(params=[PYTHON, NATIVE])
def model(request) -> str:
    return request.param


def test_validate_finds_no_problems(fmus, model):
    assert validate_fmu(str(fmus[model])) == []


def test_each_output_depends_on_its_own_input(fmus, model):
    description = read_model_description(str(fmus[model]))
    outputs = {u.variable.name: [d.name for d in u.dependencies] for u in description.outputs}
    assert outputs == {f"{n}_measured": [n] for n in NAMES}
    assert {u.variable.name: u.dependenciesKind for u in description.outputs} == {o: ["dependent"] for o in OUTPUTS}
    units = {v.name: v.unit for v in description.modelVariables}
    assert units["ddq3_measured"] == units["sigma_ddq3"] == "m/s2" and units["tau_q1"] == "s"


def test_the_zero_sensor_is_the_identity_bit_for_bit(sensing, model):
    sensor = sensing(model)
    sensor.initialize()
    rows = signal_rows(50) + [[-0.0] * len(INPUTS), [5e-324, -5e-324, 1e308, -1e308, -0.0, 0.0, 1.0, -1.0, math.pi]]
    assert bits(sensor.run(rows)) == bits(rows)


def test_outputs_follow_the_inputs_of_the_point_without_a_step(sensing, model):
    sensor = sensing(model)
    sensor.initialize(bias_q1=1.0, delay_dq1=1, tau_ddq1=0.01)
    first = sensor.read([0.5] * len(INPUTS))
    assert first[0] == 1.5 and first[3] == 0.5 and first[6] == 0.5  # n = 0: x[0], y[0] = v
    again = sensor.read([2.0] * len(INPUTS))  # same point, new inputs: feedthrough, no step taken
    assert again[0] == 3.0 and again[3] == 2.0 and again[6] == 2.0
    sensor.step()  # commits point 0 with the inputs last set (2.0)
    after = sensor.read([4.0] * len(INPUTS))
    assert after[0] == 5.0
    assert after[3] == 2.0  # delayed by one point: x[0] as committed
    a = 1.0 - math.exp(-0.001 / 0.01)
    assert after[6] == 2.0 + a * (4.0 - 2.0)
    assert sensor.fmu.getReal(sensor.output_refs) == after  # reading twice changes nothing


def test_a_step_without_a_read_commits_the_inputs_set(sensing, model):
    sensor = sensing(model)
    sensor.initialize(delay_q2=1)
    sensor.fmu.setReal(sensor.input_refs, [7.0] * len(INPUTS))
    sensor.step()
    assert sensor.read([1.0] * len(INPUTS))[1] == 7.0


def test_a_step_commits_the_last_read_not_the_inputs_set_after_it(sensing, model):
    """Gauss-Seidel with the sensor after the plant: the inputs of point n + 1 are set
    before doStep(t_n); the step still commits what was read at n."""
    rows = signal_rows(200, seed=6)
    sensor = sensing(model)
    sensor.initialize(**NOISY)
    out = [sensor.read(rows[0])]
    for n in range(1, len(rows)):
        sensor.fmu.setReal(sensor.input_refs, rows[n])
        sensor.step()
        out.append(sensor.fmu.getReal(sensor.output_refs))
    assert bits(out) == bits(model_rows(rows, NOISY))


def test_any_read_counts_as_the_last_evaluation_in_both_twins(sensing):
    """The native core evaluates before every get, so the pythonfmu FMU does too: an
    Integer read after new inputs makes them the ones the step commits."""
    runs = {}
    for model in (PYTHON, NATIVE):
        sensor = sensing(model, model)
        sensor.initialize(delay_q1=1, seed=3)
        sensor.read([1.0] * len(INPUTS))
        sensor.fmu.setReal(sensor.input_refs, [2.0] * len(INPUTS))
        assert sensor.fmu.getInteger([sensor.variables["seed"].valueReference]) == [3]
        sensor.fmu.setReal(sensor.input_refs, [4.0] * len(INPUTS))
        sensor.step()
        runs[model] = sensor.read([8.0] * len(INPUTS))
    assert runs[PYTHON] == runs[NATIVE] and runs[NATIVE][0] == 2.0


def test_the_fmu_is_the_model_bit_for_bit(sensing, model):
    rows = signal_rows(400, seed=2)
    sensor = sensing(model)
    sensor.initialize(**NOISY)
    assert bits(sensor.run(rows)) == bits(model_rows(rows, NOISY))


def test_same_seed_same_stream_twice_and_another_seed_another(sensing, model):
    rows = signal_rows(200, seed=4)
    runs = []
    for seed in (7, 7, 8):
        sensor = sensing(model, f"s{len(runs)}")
        sensor.initialize(**{**NOISY, "seed": seed})
        runs.append(sensor.run(rows))
    assert bits(runs[0]) == bits(runs[1])
    assert runs[0] != runs[2]


@pytest.mark.parametrize("serialized", [False, True])
def test_state_restore_mid_run_continues_the_same_stream(sensing, model, serialized):
    rows = signal_rows(300, seed=5)
    sensor = sensing(model)
    sensor.initialize(**NOISY)
    head = sensor.run(rows[:120])
    sensor.read(rows[120])  # a cached evaluation at point 120 is part of the state too
    state = sensor.fmu.getFMUstate()
    if serialized:
        blob = sensor.fmu.serializeFMUstate(state)
        sensor.fmu.freeFMUstate(state)
    tail = sensor.run(rows[120:])
    sensor.run(signal_rows(30, seed=9))  # go on elsewhere, then come back
    if serialized:
        state = sensor.fmu.deSerializeFMUstate(blob)
    sensor.fmu.setFMUstate(state)
    sensor.fmu.freeFMUstate(state)
    sensor.n = 120
    assert bits([sensor.fmu.getReal(sensor.output_refs)]) == bits([tail[0]])  # the restored inputs' outputs
    again = sensor.run(rows[120:])
    assert bits(again) == bits(tail)
    assert bits(head + tail) == bits(model_rows(rows, NOISY))


@pytest.mark.parametrize(
    "values, message",
    [({"sigma_q1": -1.0}, "sigma_q1 = -1.0: must be >= 0"), ({"delay_ddq3": 1001}, "delay_ddq3 = 1001: must be in 0..1000"),
     ({"tau_dq2": -0.5}, "tau_dq2 = -0.5: must be >= 0"), ({"seed": -1}, "seed = -1: must be >= 0")],
)
def test_refusals_are_one_log_line_and_an_error_status(sensing, model, values, message):
    sensor = sensing(model)
    sensor.fmu.enterInitializationMode()
    sensor.set_parameters(**values)
    status = sensor.fmu._functions["fmi2ExitInitializationMode"](sensor.fmu.component)
    assert status >= fmi2Error
    assert sensor.errors()[:1] == [f"sensor: {message}"]
    assert len([m for m in sensor.errors() if message in m]) == 1


def test_a_non_finite_input_fails_the_step_with_one_line(sensing, model):
    sensor = sensing(model)
    sensor.initialize()
    sensor.read([0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    status = sensor.fmu._functions["fmi2DoStep"](sensor.fmu.component, ctypes.c_double(0.0), ctypes.c_double(0.001), 1)
    assert status == fmi2Error
    assert sensor.errors()[:1] == ["sensor: input q3 = nan is not finite at t = 0.0"]


def test_a_non_finite_input_fails_the_step_that_commits_it(sensing, model):
    """Set after the read at point 0 it is point 1's input: step 0 goes through, step 1 fails."""
    sensor = sensing(model)
    sensor.initialize()
    sensor.read([0.0] * len(INPUTS))
    sensor.fmu.setReal(sensor.input_refs, [0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sensor.step()
    assert sensor.errors() == []
    assert math.isnan(sensor.fmu.getReal(sensor.output_refs)[2])
    status = sensor.fmu._functions["fmi2DoStep"](sensor.fmu.component, ctypes.c_double(0.001), ctypes.c_double(0.001), 1)
    assert status == fmi2Error
    assert sensor.errors()[:1] == ["sensor: input q3 = nan is not finite at t = 0.001"]


def test_a_fixed_parameter_is_refused_after_initialization(sensing, model):
    sensor = sensing(model)
    sensor.initialize()
    with pytest.raises(FMICallException):
        sensor.set_parameters(sigma_q1=1.0)
    assert sensor.errors()[:1] == ["sensor: sigma_q1 is a fixed parameter: it can only be set before initialization ends"]


def test_python_and_native_give_the_same_bits_for_the_same_inputs(sensing):
    """Both FMUs driven through fmpy with one input sequence, every feature on."""
    rows = signal_rows(1500, seed=11)
    runs = {}
    for model in (PYTHON, NATIVE):
        sensor = sensing(model, model)
        sensor.initialize(**{**NOISY, "delay_q3": 1000, "quantum_ddq3": 0.05, "sigma_q2": 2e-5})
        runs[model] = sensor.run(rows)
    assert bits(runs[PYTHON]) == bits(runs[NATIVE])
    assert any(a != b for a, b in zip(runs[NATIVE][10], rows[10]))  # the sensor did something


def test_the_native_state_restores_into_another_instance(sensing):
    rows = signal_rows(200, seed=3)
    first = sensing(NATIVE, "first")
    first.initialize(**NOISY)
    first.run(rows[:90])
    blob = first.fmu.serializeFMUstate(first.fmu.getFMUstate())
    second = sensing(NATIVE, "second")
    second.initialize(**NOISY)
    state = second.fmu.deSerializeFMUstate(blob)
    second.fmu.setFMUstate(state)
    second.fmu.freeFMUstate(state)
    second.n = first.n
    assert bits(second.run(rows[90:])) == bits(first.run(rows[90:]))
