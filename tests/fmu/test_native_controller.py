"""SsgfptControllerNative.fmu (fmus/SsgfptControllerNative/: recipe.py and the C model):
the SSGFPT controller in C, with the interface and, bit for bit, the numbers of the
pythonfmu SsgfptController.fmu."""

from __future__ import annotations

import ctypes
import math
import subprocess
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Error, fmi2OK, fmi2Warning
from fmpy.validation import validate_fmu

from controller.parameters import ControllerParameters
from controller.ssgfpt import Ssgfpt
from fmus.SsgfptControllerNative import recipe as native_controller
from fmus.toolkit import native_build
from fmus.ToraPlantNative import recipe as native_plant
from orchestrator import api
from orchestrator.ssp import load_ssp
from tests.controller_cases import THREE_FIXED_POINTS

NATIVE = "SsgfptControllerNative.fmu"
INPUTS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]
REALS_OUT = ["Q1", "qN1", "qN2", "qN3", "ddq_des", "ddq_deformed"]


# -- the FMU as a file ------------------------------------------------------------------
def test_fmpy_validate_finds_no_problem(built):
    assert validate_fmu(str(built / NATIVE)) == []


def test_the_binary_needs_no_python(built, tmp_path):
    folder = Path(extract(str(built / NATIVE), unzipdir=str(tmp_path)))
    ldd = subprocess.run(["ldd", str(folder / "binaries/linux64/SsgfptControllerNative.so")], capture_output=True,
                         text=True, check=True)
    assert "libpython" not in ldd.stdout and "not found" not in ldd.stdout
    names = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    assert not [n for n in names if n.endswith(".py")]
    assert {"documentation/README.md", "sources/ssgfptcontroller_native.c", "sources/model.h", "sources/instance.c",
            "sources/fmi2_functions.c", "sources/python_parity.c"} <= names


def _interface(description):
    return [
        (v.name, v.valueReference, v.causality, v.variability, v.type, v.start, v.description, v.initial)
        for v in description.modelVariables
    ]


def test_same_interface_as_the_python_controller(built):
    native = read_model_description(str(built / NATIVE))
    python = read_model_description(str(built / "SsgfptController.fmu"))
    # Start values as numbers: pythonfmu writes "4" where we write "4.0".
    def typed(d):
        return [(*row[:5], None if row[5] is None else float(row[5] in ("true", "1") if row[4] == "Boolean"
                            else row[5]), *row[6:]) for row in _interface(d)]
    assert typed(native) == typed(python)
    assert native.coSimulation.modelIdentifier == "SsgfptControllerNative"
    assert native.coSimulation.canGetAndSetFMUstate and native.coSimulation.canSerializeFMUstate
    assert not native.coSimulation.needsExecutionTool
    def experiment(d):
        return (float(d.defaultExperiment.startTime), float(d.defaultExperiment.stopTime),
                                float(d.defaultExperiment.stepSize))
    assert experiment(native) == experiment(python)
    for part in ("outputs", "initialUnknowns"):
        assert [u.variable.name for u in getattr(native, part)] == [u.variable.name for u in getattr(python, part)]
    names = [v.name for v in native.modelVariables]
    assert names[: len(fields(ControllerParameters))] == [f.name for f in fields(ControllerParameters)]
    assert {"x_star", "response_delay", "acc_from_velocity", "Q1_max"} <= set(names)


def test_both_c_files_compile_without_warnings(tmp_path):
    for fmu in (native_plant.recipe(), native_controller.recipe()):
        command = native_build.compile_command(fmu, tmp_path / "t.so", "")
        command = [command[0], "-pedantic", "-Werror", *command[1:]]
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
        assert result.stderr == ""


def test_the_native_system_is_the_default_system_of_the_native_fmus(built):
    with load_ssp(built / "ToraClosedLoop.ssp") as default, load_ssp(built / "ToraClosedLoopNative.ssp") as native:
        a, b = default.spec, native.spec
        assert b.name == "ToraClosedLoopNative"
        assert [c.name for c in b.components] == [c.name for c in a.components] == ["controller", "plant"]
        assert [read_model_description(str(c.fmu)).modelName for c in b.components] == [
            "SsgfptControllerNative", "ToraPlantNative"]
        assert b.connections == a.connections
        assert (b.step_size, b.start_time, b.stop_time) == (a.step_size, a.start_time, a.stop_time)
        assert b.parameter_sets == a.parameter_sets and b.parameter_sets
        assert [c.start_values for c in b.components] == [c.start_values for c in a.components]


# -- the closed loop, bit for bit -----------------------------------------------------------
SCENARIOS = {
    "default": ({}, "gauss-seidel"),
    "gains": ({"Lambda": 3.0, "Ac1": -0.6, "Ac2": -1.5, "Ac3": -1.7}, "gauss-seidel"),
    "fpt-constants": ({"Kc": 0.4, "Dc": 0.7, "Jc": 0.3}, "gauss-seidel"),
    "slots": ({"slot1": 1.3, "slot2": 1.1, "slot3": 0.7, "tau_na": 0.012}, "gauss-seidel"),
    "approximate-model": ({"M_a": 6.5, "L_a": 1.3, "m_a": 2.5, "Theta_a": 8.0, "g_a": 12.5}, "gauss-seidel"),
    "nominal-motions": (
        {"qN1_offset": 0.05, "qN1_amp": 0.3, "qN1_omega": 1.1, "qN1_phase": 0.4, "qN2_offset": -0.02,
         "qN2_amp": -0.25, "qN2_omega": 0.9, "qN2_phase": -0.3, "qN3_offset": 0.01, "qN3_amp": 0.08,
         "qN3_omega": 0.7, "qN3_phase": 0.2},
        "gauss-seidel",
    ),
    "non-adaptive": ({"adaptive": False}, "gauss-seidel"),
    "jacobi-delay-1": ({"response_delay": 1}, "jacobi"),
    "acc-from-velocity": ({"acc_from_velocity": True}, "gauss-seidel"),
    "saturation": ({"Q1_max": 25.0}, "gauss-seidel"),
}
STOP_TIME = 4.5  # past the q1 -> q2 -> q3 slot changes of the default and changed slots


def _run(system, values, algorithm, replace=None):
    return api.simulate(
        system,
        stop_time=STOP_TIME,
        parameters={f"controller.{k}": v for k, v in values.items()},
        algorithm=algorithm,
        replace=replace,
    )


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_closed_loop_is_bit_identical_to_the_python_controller(built, scenario):
    values, algorithm = SCENARIOS[scenario]
    system, native_system = built / "ToraClosedLoop.ssp", built / "ToraClosedLoopNative.ssp"
    runs = {
        "python plant": (
            _run(system, values, algorithm),
            _run(system, values, algorithm, {"controller": built / NATIVE}),
        ),
        "native plant": (
            _run(system, values, algorithm, {"plant": built / "ToraPlantNative.fmu"}),
            _run(native_system, values, algorithm),
        ),
    }
    for plant, (python, native) in runs.items():
        assert list(native.columns) == list(python.columns)
        assert len(native) == len(python) == round(STOP_TIME / 0.001) + 1
        for column in ("plant.q1", "plant.q2", "plant.q3", "controller.Q1"):
            difference = float(np.max(np.abs(native[column].to_numpy() - python[column].to_numpy())))
            assert difference == 0.0, f"{scenario}, {plant}: max |native - python| of {column} is {difference!r}"
        assert np.array_equal(native.to_numpy(), python.to_numpy()), f"{scenario}, {plant}: some column differs"
        assert python["plant.q1"].abs().max() > 0.05  # it really moved
        assert set(python["controller.active_axis"]) == {1, 2, 3}
    adaptive = runs["python plant"][0]["controller.adaptivity_on"]
    assert adaptive.any() == values.get("adaptive", True)
    if scenario == "saturation":
        assert runs["python plant"][0]["controller.Q1"].abs().max() == 25.0


# -- one instance driven by hand ----------------------------------------------------------------
class Slave:
    """One FMU2Slave instance with a logger that keeps (status, message)."""

    def __init__(self, fmu: Path, unzip_dir: Path, name: str = "controller") -> None:
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((status, message.decode("utf-8", "replace") if message else ""))

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status >= fmi2Error]

    def raw_set(self, name: str, value) -> int:
        """The status of one set, without fmpy raising on errors."""
        v = self.variables[name]
        function, kind = {"Real": ("fmi2SetReal", ctypes.c_double), "Integer": ("fmi2SetInteger", ctypes.c_int),
                          "Boolean": ("fmi2SetBoolean", ctypes.c_int)}[v.type]
        return self.fmu._functions[function](self.fmu.component, (ctypes.c_uint * 1)(v.valueReference), 1,
                                             (kind * 1)(value))

    def set(self, **values) -> None:
        for name, value in values.items():
            assert self.raw_set(name, value) == fmi2OK, self.errors()

    def get(self, *names) -> list:
        out = []
        for name in names:
            v = self.variables[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}[v.type]
            out.append(getter([v.valueReference])[0])
        return out

    def step(self, k: int, h: float = 0.001) -> int:
        """Inputs as a smooth function of t = k h (a plant that moves), then one step."""
        t = k * h
        self.set(**{name: 0.3 * math.sin(0.7 * t + i) + 0.01 * i for i, name in enumerate(INPUTS)})
        return self.fmu._functions["fmi2DoStep"](self.fmu.component, t, h, 1)

    def free(self) -> None:
        self.fmu.freeInstance()


OUTPUTS = ["Q1", "active_axis", "adaptivity_on", "qN1", "qN2", "qN3", "ddq_des", "ddq_deformed"]


@pytest.fixture
def slave(built, tmp_path_factory):
    made = []

    def make(model="SsgfptControllerNative", name="controller"):
        fmu = built / f"{model}.fmu"
        made.append(Slave(fmu, Path(extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(model)))), name))
        return made[-1]

    yield make
    for s in made:
        s.free()


@pytest.mark.parametrize("values", [{}, {"response_delay": 3}, {"acc_from_velocity": True}, {"Q1_max": 0.5}])
def test_driven_alone_it_gives_the_python_controllers_outputs(slave, values):
    native, python = slave(), slave("SsgfptController")
    for s in (native, python):
        s.fmu.enterInitializationMode()
        s.set(**values)
        s.fmu.exitInitializationMode()
    for k in range(2500):
        assert native.step(k) == python.step(k) == fmi2OK
        assert native.get(*OUTPUTS) == python.get(*OUTPUTS), k


@pytest.mark.parametrize("values", [{}, {"Kc": 0.4, "Dc": 0.7, "Jc": 0.3}, {"Kc": 2.0, "Dc": 0.1, "Jc": 1.5}])
def test_x_star_follows_kc_dc_jc_as_in_python(slave, values):
    native, python = slave(), slave("SsgfptController")
    for s in (native, python):
        s.fmu.enterInitializationMode()
        s.set(**values)
    assert native.get("x_star") == python.get("x_star")
    expected = Ssgfpt(**{"Kc": 0.5, "Dc": 0.6, "Jc": 0.2, **values}).x_star
    assert native.get("x_star") == [expected]
    native.fmu.exitInitializationMode()
    assert native.get("x_star") == [expected]


# -- refusals ----------------------------------------------------------------------------------
BAD = [
    {"Lambda": -1.0},
    {"Kc": math.nan},
    {"Ac2": math.inf},
    {"slot1": 0.001},
    {"tau_na": -0.1},
    {"contraction_floor": -1e-9, "tau_na": -0.1},
    {"response_delay": 1001},
    {"response_delay": -1},
    {"Q1_max": 0.0, "M_a": -7.5},
    THREE_FIXED_POINTS,
    {"Kc": 50.0, "Dc": 0.6, "Jc": 0.2},
]


@pytest.mark.parametrize("values", BAD, ids=lambda v: ",".join(f"{k}={v[k]!r}" for k in v))
def test_bad_parameters_refuse_initialization_naming_the_variable(slave, values):
    controller = slave()
    controller.fmu.enterInitializationMode()
    controller.set(**values)
    with pytest.raises(FMICallException) as caught:
        controller.fmu.exitInitializationMode()
    assert caught.value.status == fmi2Error
    problems = ControllerParameters(**values).problems()
    assert problems
    # Exactly the Python controller's message: every 'name = value: allowed range'.
    assert controller.errors()[-1] == "controller: " + "; ".join(problems)
    assert any(name in controller.errors()[-1] for name in values)


def test_parameters_set_after_initialization(slave):
    controller = slave()
    controller.fmu.enterInitializationMode()
    controller.fmu.exitInitializationMode()
    for k in range(100):
        controller.step(k)
    assert controller.raw_set("Lambda", -2.0) == fmi2Error
    assert controller.errors()[-1] == "controller: Lambda = -2.0: must be > 0"
    assert controller.get("Lambda") == [4.0]  # taken back
    assert controller.raw_set("Kc", 0.4) == fmi2Error
    assert controller.errors()[-1] == "controller: Kc is a fixed parameter: it can only be set before initialization ends"
    assert controller.raw_set("x_star", 1.0) == fmi2Error
    controller.set(Ac2=-1.0, adaptive=False)  # tunable and valid
    assert controller.step(100) == fmi2OK
    assert controller.get("adaptivity_on") == [False]


def test_a_non_finite_input_is_an_error_naming_it(slave):
    controller = slave()
    controller.fmu.enterInitializationMode()
    controller.fmu.exitInitializationMode()
    controller.step(0)
    before = controller.get(*OUTPUTS)
    controller.set(dq2=math.nan)
    assert controller.fmu._functions["fmi2DoStep"](controller.fmu.component, 0.5, 0.001, 1) == fmi2Error
    assert controller.errors()[-1] == "controller: input dq2 = nan is not finite at t = 0.5"
    assert controller.get(*OUTPUTS) == before


def test_saturation_is_warned_once(slave):
    controller = slave()
    controller.fmu.enterInitializationMode()
    controller.set(Q1_max=0.01)
    controller.fmu.exitInitializationMode()
    for k in range(50):
        assert controller.step(k) == fmi2OK
    warnings = [text for status, text in controller.messages if status == fmi2Warning]
    assert warnings == ["controller: |Q1| saturated at Q1_max = 0.01 at t = 0.0 (further saturations are counted, not logged)"]


# -- FMU state ----------------------------------------------------------------------------------
def _roundtrip(controller, restore, start=1000, stop=1700):
    for k in range(start):
        controller.step(k)
    state = controller.fmu.getFMUstate()
    for k in range(start, stop):
        controller.step(k)
    first = controller.get(*OUTPUTS)
    restore(state)
    for k in range(start, stop):
        controller.step(k)
    return first, controller.get(*OUTPUTS)


@pytest.mark.parametrize("values", [{}, {"response_delay": 2}, {"acc_from_velocity": True}])
def test_get_set_and_serialized_fmu_state_round_trips(slave, values):
    controller = slave()
    controller.fmu.enterInitializationMode()
    controller.set(**values)
    controller.fmu.exitInitializationMode()
    first, second = _roundtrip(controller, controller.fmu.setFMUstate)
    assert first == second

    other = slave(name="other")  # a fresh instance, with nothing set, takes over a serialized state
    held = {}

    def through_bytes(state):
        held["data"] = bytes(controller.fmu.serializeFMUstate(state))
        copy = other.fmu.deSerializeFMUstate(held["data"])
        other.fmu.setFMUstate(copy)
        other.fmu.freeFMUstate(copy)

    fresh = slave(name="again")
    fresh.fmu.enterInitializationMode()
    fresh.set(**values)
    fresh.fmu.exitInitializationMode()
    for k in range(1000):
        fresh.step(k)
    controller = fresh
    state = controller.fmu.getFMUstate()
    through_bytes(state)
    for k in range(1000, 1700):
        other.step(k)
        fresh.step(k)
    assert other.get(*OUTPUTS) == fresh.get(*OUTPUTS) == first
    with pytest.raises(FMICallException):
        other.fmu.deSerializeFMUstate(b"\0" * len(held["data"]))
