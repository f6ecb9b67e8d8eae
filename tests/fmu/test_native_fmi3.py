"""The FMI 3.0 variants of the native FMUs (fmus/toolkit/native/fmi3_functions.c over the same
model core; out/fmi3/): valid against the FMI 3.0 schema, the instantiation token
checked, the same numbers as the FMI 2.0 FMUs to the last bit (each reference set
reproduced exactly; plant runs at steps where the integrator rejects substeps), FMU
state get/set/serialize."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from fmus.build import FMU_FOLDER, NATIVE_MODELS, build_model, build_native_fmi3
from fmus.ToraPlantNative.recipe import load_physics
from tests.helpers import c_compiler

# They build native FMUs: the integration tier (see tests/conftest.py).
pytestmark = [pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs"),
              pytest.mark.integration, pytest.mark.fmu_build]
MODELS = ["ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative"]


@pytest.fixture(scope="module")
def fmi3(tmp_path_factory) -> dict[str, Path]:
    return build_native_fmi3(tmp_path_factory.mktemp("fmi3"))


@pytest.fixture(scope="module")
def fmi2(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("fmi2")
    return {model: build_model(model, out, references=False) for model in NATIVE_MODELS}


@pytest.mark.parametrize("model", MODELS)
def test_valid_fmi3_with_an_instantiation_token(fmi3, fmi2, model):
    assert validate_fmu(str(fmi3[model])) == []
    description = read_model_description(str(fmi3[model]))
    assert description.fmiVersion == "3.0"
    assert description.instantiationToken.startswith("{")
    assert description.coSimulation.canGetAndSetFMUstate and description.coSimulation.canSerializeFMUstate
    assert (description.modelExchange is not None) == (model == "ToraPlantNative")
    names = zipfile.ZipFile(fmi3[model]).namelist()
    assert f"binaries/x86_64-linux/{model}.so" in names
    assert {"sources/buildDescription.xml", "sources/model_guid.h", "sources/fmi3_functions.c"} <= set(names)
    assert any(name.startswith("extra/org.fmi-standard.fmi-ls-ref/") for name in names)
    # the same variables with the same value references as FMI 2.0, and the time
    two = read_model_description(str(fmi2[model]))
    same = [(v.name, v.valueReference, v.causality, v.variability) for v in two.modelVariables]
    three = [(v.name, v.valueReference, v.causality, v.variability) for v in description.modelVariables]
    assert three[0][0] == "time" and three[0][2] == "independent"
    assert three[1:] == same
    assert [u.variable.name for u in description.outputs] == [u.variable.name for u in two.outputs]


def test_a_wrong_token_is_refused_with_a_message(fmi3, tmp_path):
    model = "ToraPlantNative"
    description = read_model_description(str(fmi3[model]))
    messages = []
    fmu = FMU3Slave(guid="{not-this-one}", unzipDirectory=extract(str(fmi3[model]), unzipdir=str(tmp_path)),
                    modelIdentifier=model, instanceName="wrong")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: messages.append(message))
    assert any(b"wrong instantiation token" in m for m in messages), messages
    assert description.instantiationToken != "{not-this-one}"


def _start_values(folder: Path) -> dict[str, str]:
    """The --start-values of the set's README command (name value pairs)."""
    command = next(line for line in (folder / "README.md").read_text().splitlines() if line.startswith("fmpy simulate"))
    words = command.split()
    if "--start-values" not in words:
        return {}
    pairs = words[words.index("--start-values") + 1:]
    pairs = pairs[: next((i for i, w in enumerate(pairs) if w.startswith("--")), len(pairs))]
    return dict(zip(pairs[::2], pairs[1::2]))


def _typed(value: str) -> object:
    if value.lower() in ("true", "false"):
        return value.lower() == "true"
    if value.lstrip("-").isdigit():  # an Integer (e.g. the sensor's seed and delays)
        return int(value)
    return float(value)


def _reference_sets(model: str) -> list[Path]:
    return sorted(p.parent for p in (FMU_FOLDER / model / "references").rglob(f"{model}_ref.csv"))


@pytest.mark.parametrize("model, folder", [(m, f) for m in MODELS for f in _reference_sets(m)],
                         ids=lambda x: x if isinstance(x, str) else "/".join(x.parts[-2:]))
def test_fmi3_reproduces_each_reference_set_to_the_last_bit(fmi3, model, folder):
    reference = read_csv(str(folder / f"{model}_ref.csv"))
    inputs = folder / f"{model}_in.csv"
    result = simulate_fmu(str(fmi3[model]), stop_time=float(reference["time"][-1]), output_interval=0.001,
                          input=read_csv(str(inputs)) if inputs.exists() else None,
                          start_values={k: _typed(v) for k, v in _start_values(folder).items()},
                          output=list(reference.dtype.names[1:]))
    assert len(result) == len(reference)
    for name in reference.dtype.names:
        assert np.array_equal(result[name].astype(float), reference[name].astype(float)), name


@pytest.mark.parametrize("step", [0.001, 0.007, 0.05, 0.3])
def test_fmi3_plant_equals_fmi2_and_python_at_steps_with_rejected_substeps(fmi2, fmi3, step):
    """A torque staircase from a tilted start, at steps where the Dormand-Prince
    integrator rejects substeps (asserted on the Python integrator), a path the 1 ms
    loop never takes: FMI 3.0 = FMI 2.0 = toraplant_physics.py to the last bit."""
    times = np.arange(0.0, 3.0 + step / 2, step)
    staircase = np.array([(t, 8.0 * np.sin(3.0 * t), 0.5, -1.0) for t in times],
                         dtype=[("time", float), ("Q1", float), ("Q2", float), ("Q3", float)])
    runs = [simulate_fmu(str(fmus["ToraPlantNative"]), stop_time=float(times[-1]), step_size=step,
                         output_interval=step, start_values={"q1_0": 0.4, "dq3_0": 0.2}, input=staircase)
            for fmus in (fmi2, fmi3)]
    states = ("q1", "q2", "q3", "dq1", "dq2", "dq3")
    for name in (*states, "ddq1", "ddq2", "ddq3"):
        assert np.array_equal(runs[0][name], runs[1][name]), name
    physics = load_physics()
    integrator = physics.DormandPrince45(physics.ToraDynamics(5.0, 1.0, 2.0, 6.0, 9.81), 1e-10, 1e-12)
    y, python = [0.4, 0.0, 0.0, 0.0, 0.0, 0.2], []
    for row in staircase[:-1]:
        python.append(list(y))
        y = integrator.advance_by(y, step, (row["Q1"], row["Q2"], row["Q3"]), row["time"])
    python.append(list(y))
    assert len(runs[1]) == len(python)
    for i, name in enumerate(states):
        assert runs[1][name].tolist() == [state[i] for state in python], name
    if step >= 0.05:
        assert integrator.rejected > 0


@pytest.mark.parametrize("model", MODELS)
def test_fmu_state_get_set_and_serialize(fmi3, model, tmp_path):
    description = read_model_description(str(fmi3[model]))
    outputs = [v.valueReference for v in description.modelVariables
               if v.causality == "output" and v.type == "Float64"]
    fmu = FMU3Slave(guid=description.instantiationToken, unzipDirectory=extract(str(fmi3[model]), unzipdir=str(tmp_path)),
                    modelIdentifier=model, instanceName="state")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    t, h = 0.0, 0.001
    if model == "ToraPlantNative":
        fmu.setFloat64([v.valueReference for v in description.modelVariables if v.name == "Q1"], [3.0])
    for _ in range(200):
        fmu.doStep(t, h)
        t += h
    state = fmu.getFMUState()
    data = fmu.serializeFMUState(state)
    for _ in range(300):
        fmu.doStep(t, h)
        t += h
    after = fmu.getFloat64(outputs)
    fmu.setFMUState(state)
    t = 0.2
    for _ in range(300):
        fmu.doStep(t, h)
        t += h
    assert fmu.getFloat64(outputs) == after
    restored = fmu.deserializeFMUState(data)
    fmu.setFMUState(restored)
    t = 0.2
    for _ in range(300):
        fmu.doStep(t, h)
        t += h
    assert fmu.getFloat64(outputs) == after
    fmu.freeFMUState(state)
    fmu.freeFMUState(restored)
    fmu.terminate()
    fmu.freeInstance()


def test_every_fmi3_fmu_of_the_build_is_valid(built):
    fmus = sorted((built / "fmi3").glob("*.fmu"))
    assert [p.name for p in fmus] == ["SsgfptControllerNative.fmu", "ToraClosedLoopNative.fmu", "ToraPlantNative.fmu",
                                      "ToraSensorNative.fmu"]
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == [], fmu.name
        assert read_model_description(str(fmu)).fmiVersion == "3.0"


def test_the_fmi3_closed_loop_gives_the_jacobi_run_bit_for_bit(built, tmp_path):
    """fmpy's container around the FMI 3.0 plant and controller = tora-cosim run of the
    native system (FMI 2.0 FMUs), Jacobi with the Jacobi parameter set."""
    from tests.fmpy_cli import column_differences, read_result, run_program

    fmu = built / "fmi3" / "ToraClosedLoopNative.fmu"
    run_program(f"fmpy simulate {fmu} --stop-time 5 --output-interval 0.001 --output-file r.csv", tmp_path)
    run_program(f"tora-cosim run --system {built / 'ToraClosedLoopNative.ssp'} --algorithm jacobi "
                "--parameter-set jacobi --stop-time 5 --output j.csv --no-progress", tmp_path)
    fmu_run, master_run = read_result(tmp_path / "r.csv"), read_result(tmp_path / "j.csv")
    assert len(fmu_run) == 5001
    differences = column_differences(fmu_run, master_run)
    outputs = {v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"}
    assert set(differences) == outputs
    assert max(differences.values()) == 0.0, {c: d for c, d in differences.items() if d}
