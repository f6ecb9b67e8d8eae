"""ToraPlantNative.fmu (fmus/ToraPlantNative/: recipe.py and toraplant_native.c):
the exact plant in C, with the interface and the numbers of the pythonfmu ToraPlant.fmu."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    fmi2Error,
    fmi2OK,
)
from fmpy.validation import validate_fmu

from fmus.build import build_model
from fmus.toolkit import native_build
from fmus.toolkit.native_build import CompilerNotFound, NativeBuildError
from fmus.ToraPlantNative import recipe as native_plant
from orchestrator import api
from orchestrator.tora import system as tora
from tests.helpers import c_compiler
from tests.native_slave import OUTPUTS, Slave
from tests.plant import PlantParameters

# Only a machine without a compiler skips; with one, a failing compile fails the tests.
HAVE_CC = c_compiler() is not None
pytestmark = pytest.mark.skipif(not HAVE_CC, reason="no C compiler ($CC or cc on PATH) to build ToraPlantNative.fmu")


@pytest.fixture(scope="module")
def native_fmu(tmp_path_factory) -> Path:
    return build_model("ToraPlantNative", tmp_path_factory.mktemp("native"), references=False)


@pytest.fixture(scope="module")
def native_dir(native_fmu, tmp_path_factory) -> Path:
    return Path(extract(str(native_fmu), unzipdir=str(tmp_path_factory.mktemp("native_x"))))


@pytest.fixture
def slave(native_fmu, native_dir):
    made = []

    def make(name="plant"):
        made.append(Slave(native_fmu, native_dir, name))
        return made[-1]

    yield make
    for s in made:
        s.free()


# -- the FMU as a file ------------------------------------------------------------------
def test_fmpy_validate_finds_no_problem(native_fmu):
    assert validate_fmu(str(native_fmu)) == []


def test_the_binary_needs_no_python(native_dir):
    binary = native_dir / "binaries" / "linux64" / "ToraPlantNative.so"
    ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, check=True)
    assert "libpython" not in ldd.stdout
    assert "not found" not in ldd.stdout
    names = {p.relative_to(native_dir).as_posix() for p in native_dir.rglob("*") if p.is_file()}
    assert not [n for n in names if n.endswith(".py")]
    assert {"modelDescription.xml", "binaries/linux64/ToraPlantNative.so", "documentation/README.md"} <= names


def test_same_interface_as_the_python_plant(native_fmu, built):
    native = read_model_description(str(native_fmu))
    python = read_model_description(str(built / "ToraPlant.fmu"))

    def interface(description):
        return [
            (v.name, v.causality, v.variability, v.type, None if v.start is None else float(v.start), v.description, v.initial)
            for v in description.modelVariables
        ]

    assert interface(native) == interface(python)
    assert native.coSimulation.modelIdentifier == "ToraPlantNative"
    assert native.coSimulation.canGetAndSetFMUstate and native.coSimulation.canSerializeFMUstate

    def experiment(d):
        e = d.defaultExperiment
        return float(e.startTime), float(e.stopTime), float(e.stepSize)

    assert experiment(native) == experiment(python) == (0.0, 30.0, 0.001)
    assert [u.variable.name for u in native.outputs] == [u.variable.name for u in python.outputs] == OUTPUTS
    assert [u.variable.name for u in native.initialUnknowns] == OUTPUTS


def test_the_c_file_compiles_without_warnings(tmp_path):
    result = subprocess.run(
        [
            "cc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", "-O2",
            f"-I{native_build.fmpy_include_dir()}", f"-I{native_build.COMMON_FOLDER}", "-o", str(tmp_path / "t.so"),
            *(str(path) for path in native_plant.recipe().sources if path.suffix == ".c"), "-lm",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_a_missing_compiler_is_a_one_line_error(tmp_path):
    with pytest.raises(CompilerNotFound) as caught:
        build_model("ToraPlantNative", tmp_path, cc="no-such-c-compiler-here", references=False)
    assert isinstance(caught.value, RuntimeError)
    assert "no-such-c-compiler-here" in str(caught.value) and "\n" not in str(caught.value)
    assert not list(tmp_path.iterdir())


def test_a_stale_c_variable_table_stops_the_build():
    variables = native_plant.model_variables()
    source = native_plant.SOURCE.read_text()
    native_build.check_variable_table(variables, source)
    with pytest.raises(NativeBuildError, match="g = 9.80665"):
        native_build.check_variable_table(variables, source.replace("X(g, 9.81, FIXED)", "X(g, 9.80665, FIXED)"))
    with pytest.raises(NativeBuildError):
        native_build.check_variable_table(variables, source.replace("X(ddq3, 0.0, OUTPUT)", ""))


def test_rebuilding_gives_the_same_guid_and_leaves_no_temporary_file(native_fmu, tmp_path):
    again = build_model("ToraPlantNative", tmp_path, references=False)
    assert read_model_description(str(again)).guid == read_model_description(str(native_fmu)).guid
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ToraPlantNative.fmu"]  # no temporary left


# -- numbers: native against Python -------------------------------------------------------
def test_standalone_response_agrees_with_the_python_plant(native_fmu, built):
    settings = dict(stop_time=2.0, output_interval=0.001, start_values={"Q1": 1.0})
    native = simulate_fmu(str(native_fmu), **settings)
    python = simulate_fmu(str(built / "ToraPlant.fmu"), **settings)
    assert len(native) == len(python) == 2001
    assert np.array_equal(native["time"], python["time"])
    differences = {name: float(np.max(np.abs(native[name] - python[name]))) for name in OUTPUTS}
    print("standalone max |native - python|:", differences)
    assert max(differences.values()) == 0.0, differences  # the C file promises the last bit
    assert abs(native["q1"][-1]) > 0.1


def _closed_loop(controller, plant, algorithm, controller_values):
    return api.run_components(
        [("controller", controller), ("plant", plant)],
        tora.closed_loop_connections(),
        {"controller": dict(controller_values), "plant": {}},
        start_time=0.0,
        stop_time=6.0,
        step_size=0.001,
        algorithm=algorithm,
        output=None,
        record=True,
        decimation=1,
        progress=False,
        observers=(),
        label="native",
    )


@pytest.mark.parametrize(
    "algorithm, controller_values", [("gauss-seidel", {}), ("jacobi", {"response_delay": 1})], ids=["gauss-seidel", "jacobi"]
)
def test_closed_loop_agrees_with_the_python_plant(native_fmu, built, algorithm, controller_values):
    controller = built / "SsgfptController.fmu"
    native = _closed_loop(controller, native_fmu, algorithm, controller_values)
    python = _closed_loop(controller, built / "ToraPlant.fmu", algorithm, controller_values)
    assert list(native.columns) == list(python.columns)
    assert len(native) == len(python) == 6001
    difference = (native - python).abs().max()
    print(f"closed loop ({algorithm}) max |native - python|: {difference.max()!r}")
    print(difference[difference > 0].to_dict())
    assert difference.max() == 0.0, difference[difference > 0]
    assert native["plant.q1"].abs().max() > 0.1  # it really moved


# -- errors ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "values",
    [
        {"m": -1.0},
        {"M": 0.0},
        {"Theta": -0.0},
        {"L": math.nan},
        {"g": math.inf, "M": -2.0},
        {"rtol": 1e-15},
        {"rtol": 0.2},
        {"atol": 0.0},
        {"atol": 0.10000000000000002},
        {"M": -5.0, "rtol": 1.0, "atol": -1e-12},
    ],
    ids=lambda v: ",".join(f"{k}={v[k]!r}" for k in v),
)
def test_bad_parameters_refuse_initialization_naming_the_variable(slave, values):
    plant = slave()
    plant.fmu.enterInitializationMode()
    plant.set(**values)
    with pytest.raises(FMICallException) as caught:
        plant.fmu.exitInitializationMode()
    assert caught.value.status == fmi2Error
    problems = PlantParameters(**values).problems()
    assert problems
    errors = [m for m in plant.messages if m[0] == fmi2Error]
    assert errors and errors[-1][1] == "logStatusError"
    # Exactly the Python plant's message: every 'name = value: allowed range'.
    assert errors[-1][2] == "plant: " + "; ".join(problems)
    for name in values:
        if any(p.startswith(f"{name} = ") for p in problems):
            assert f"{name} = " in errors[-1][2]


def test_m_minus_one_names_m(slave):
    plant = slave()
    plant.fmu.enterInitializationMode()
    plant.set(m=-1.0)
    status = plant.raw("fmi2ExitInitializationMode")
    assert status == fmi2Error
    assert plant.errors() == ["plant: m = -1.0: must be > 0"]


@pytest.mark.parametrize("values", [{"rtol": 1e-14}, {"rtol": 0.1}, {"atol": 0.1}, {"atol": 5e-324}, {"g": -9.81}])
def test_boundary_values_are_accepted(slave, values):
    plant = slave()
    plant.initialize(**values)
    plant.step(0.0, 0.001)
    assert plant.errors() == []


def test_accelerations_undefined_at_the_initial_state_is_an_error(slave):
    plant = slave()  # M so small that 1 - m/(m+M) rounds to 0: Python divides by zero
    plant.fmu.enterInitializationMode()
    plant.set(M=1e-300)
    assert plant.raw("fmi2ExitInitializationMode") == fmi2Error
    assert plant.errors()[-1].endswith("(float division by zero)")


def test_tolerances_retuned_after_initialization_are_validated(slave):
    plant = slave()
    plant.initialize()
    plant.run(0.0, 0.1)
    assert plant.raw_set("rtol", 0.5) == fmi2Error
    assert plant.errors()[-1] == "plant: rtol = 0.5: must be in [1e-14, 0.1]"
    assert plant.get("rtol") == [1e-10]  # taken back
    plant.set(atol=1e-9)  # a valid retune is fine
    plant.run(0.1, 0.2)
    status = plant.raw_set("M", 3.0)
    assert status == fmi2Error and "fixed parameter" in plant.errors()[-1]
    assert plant.get("M") == [5.0]


def test_a_non_finite_input_ends_the_step_with_an_error_giving_the_time(slave):
    plant = slave()
    plant.initialize()
    t = plant.run(0.0, 1.5)
    before = plant.get(*OUTPUTS)
    plant.set(Q1=math.nan)
    status = plant.raw("fmi2DoStep", t, 0.001, 1)
    assert status == fmi2Error
    assert plant.errors()[-1] == "plant: non-finite input Q = (nan, 0.0, 0.0) at t = 1.5"
    assert plant.get(*OUTPUTS) == before


def test_an_integrator_that_cannot_meet_its_tolerance_fails_like_the_python_one(slave, built, tmp_path):
    plant = slave()
    plant.initialize(Q1=1e300)
    assert plant.raw("fmi2DoStep", 0.25, 0.001, 1) == fmi2Error
    message = plant.errors()[-1]
    assert "too small to meet rtol = 1e-10, atol = 1e-12 at t = 0.25" in message
    python = Slave(built / "ToraPlant.fmu", Path(extract(str(built / "ToraPlant.fmu"), unzipdir=str(tmp_path))))
    try:
        python.initialize(Q1=1e300)
        status = python.raw("fmi2DoStep", 0.25, 0.001, 1)
        assert status > fmi2OK  # pythonfmu: fmi2Discard
        assert _same_message(python.errors()[-1], message)
    finally:
        python.free()


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|nan|inf)")


def _same_message(a: str, b: str) -> bool:
    """The same text, and numbers equal to 1e-9 (a last-bit change of the Python
    integrator must not break this test; a change of its rules must)."""
    if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
        return False
    return all(math.isclose(float(x), float(y), rel_tol=1e-9) for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b)))


def test_communication_points_snap_to_the_grid_like_the_python_plant(slave, built, tmp_path):
    """Times summed as t += h (as Ecos does) and steps taken as differences of such
    times land on t0 + k h and h: the same trajectory as with k h and h."""
    python = Slave(built / "ToraPlant.fmu", Path(extract(str(built / "ToraPlant.fmu"), unzipdir=str(tmp_path))))
    by_count, by_sum = slave("by_count"), slave("by_sum")
    try:
        for s in (python, by_count, by_sum):
            s.initialize(Q1=1.0)
        times = [0.0]
        for _ in range(1500):
            times.append(times[-1] + 0.001)
        steps = np.diff(times)
        assert times[-1] != 1.5 and len(set(steps)) > 1  # the sums drift, the steps vary
        for k in range(1500):
            by_count.step(k * 0.001, 0.001)
            by_sum.step(times[k], float(steps[k]))
            python.step(times[k], float(steps[k]))
        assert by_sum.get(*OUTPUTS) == by_count.get(*OUTPUTS)
        assert by_sum.get(*OUTPUTS) == python.get(*OUTPUTS)
    finally:
        python.free()


# -- initialization mode, instances, FMU state -------------------------------------------
def test_outputs_follow_parameters_and_inputs_during_initialization(slave, built, tmp_path):
    python = Slave(built / "ToraPlant.fmu", Path(extract(str(built / "ToraPlant.fmu"), unzipdir=str(tmp_path))))
    native = slave()
    try:
        for s in (native, python):
            s.fmu.enterInitializationMode()
        seen = {id(native): [], id(python): []}
        for values in ({}, {"Q1": 1.0}, {"q1_0": 0.3, "dq1_0": -0.2}, {"m": 2.5, "Q3": 0.5}, {"m": -1.0}):
            for s in (native, python):
                if values:
                    s.set(**values)
                seen[id(s)].append(s.get(*OUTPUTS))
        assert seen[id(native)] == seen[id(python)]
        assert seen[id(native)][1][6] != seen[id(native)][0][6]  # ddq1 followed Q1
        assert seen[id(native)][2][0] == 0.3  # q1 followed q1_0
        assert seen[id(native)][4] == seen[id(native)][3]  # an invalid value changes nothing
        for s in (native, python):
            s.set(m=2.5)
            s.fmu.exitInitializationMode()
        assert native.get(*OUTPUTS) == python.get(*OUTPUTS)
    finally:
        python.free()


def test_two_instances_keep_separate_state(slave):
    a, b = slave("a"), slave("b")
    a.initialize(Q1=1.0)
    b.initialize(Q1=-2.0, q1_0=0.1, m=3.0)
    h = 0.001
    for k in range(1000):  # interleaved
        a.step(k * h, h)
        b.step(k * h, h)
    together = a.get(*OUTPUTS), b.get(*OUTPUTS)
    alone = []
    for values in ({"Q1": 1.0}, {"Q1": -2.0, "q1_0": 0.1, "m": 3.0}):
        c = slave("c")
        c.initialize(**values)
        c.run(0.0, 1.0)
        alone.append(c.get(*OUTPUTS))
    assert together == tuple(alone)
    assert together[0] != together[1]


def _state_roundtrip(plant, restore):
    plant.initialize(Q1=1.0)
    t = plant.run(0.0, 1.0)
    state = plant.fmu.getFMUstate()
    plant.run(t, 1.5)
    first = plant.get(*OUTPUTS)
    restore(state)
    assert plant.get(*OUTPUTS) != first  # back at 1 s
    plant.run(t, 1.5)
    return state, first, plant.get(*OUTPUTS)


def test_get_and_set_fmu_state(slave):
    plant = slave()
    state, first, second = _state_roundtrip(plant, lambda s: plant.fmu.setFMUstate(s))
    assert second == first
    plant.fmu.freeFMUstate(state)


def test_serialized_fmu_state_round_trip(slave):
    plant = slave()
    holder = {}

    def restore(state):
        data = plant.fmu.serializeFMUstate(state)
        holder["data"] = bytes(data)
        plant.fmu.freeFMUstate(state)
        copy = plant.fmu.deSerializeFMUstate(holder["data"])
        plant.fmu.setFMUstate(copy)
        holder["state"] = copy

    _, first, second = _state_roundtrip(plant, restore)
    assert second == first
    assert plant.fmu.serializeFMUstate(holder["state"]) == holder["data"]
    plant.fmu.freeFMUstate(holder["state"])
    # Into a fresh instance: the state includes parameters, inputs, mode and the step proposal.
    other = slave("other")
    restored = other.fmu.deSerializeFMUstate(holder["data"])
    other.fmu.setFMUstate(restored)
    other.fmu.freeFMUstate(restored)
    other.run(1.0, 1.5)
    assert other.get(*OUTPUTS) == first
    # A foreign byte string is refused.
    with pytest.raises(FMICallException):
        other.fmu.deSerializeFMUstate(b"\0" * len(holder["data"]))
