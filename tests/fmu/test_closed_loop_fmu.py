"""ToraClosedLoop.fmu: the closed loop as one FMU (fmpy's container), run by
``fmpy simulate``, libcosimpy and the ``ecos`` program as a user would run them.

Expectations come from outside the container: our master's Jacobi run of the SSP
(the same FMUs, a master of our own) and the nested FMUs' model descriptions."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from tests.fmpy_cli import column_differences, read_result, run_program

ROOT = Path(__file__).resolve().parents[1]
FMU = "ToraClosedLoop.fmu"
SMALL_STOP = 3.0


@pytest.fixture(scope="module", params=["ToraClosedLoop", "ToraClosedLoopNative"])
def full_runs(request, built, tmp_path_factory):
    """30 s at 1 ms: fmpy simulate on the FMU and tora-cosim run on its SSP (Jacobi);
    the pythonfmu closed loop and the one of the native FMUs."""
    name = request.param
    out = tmp_path_factory.mktemp(name)
    run_program(f"fmpy simulate {built / name}.fmu --stop-time 30 --output-interval 0.001 --output-file r.csv", out)
    run_program(f"tora-cosim run --system {built / name}.ssp --algorithm jacobi --parameter-set jacobi "
                "--output j.csv --no-progress", out)
    return read_result(out / "r.csv"), read_result(out / "j.csv"), built / f"{name}.fmu"


def test_fmpy_simulate_gives_the_jacobi_run_bit_for_bit(full_runs):
    fmu_run, master_run, fmu = full_runs
    assert len(fmu_run) == 30001 and fmu_run["time"].iloc[0] == 0.0  # the row after initialization first
    differences = column_differences(fmu_run, master_run)
    outputs = {v.name for v in read_model_description(fmu).modelVariables if v.causality == "output"}
    assert set(differences) == outputs  # every output of the FMU is compared
    assert max(differences.values()) == 0.0, {c: d for c, d in differences.items() if d}


def test_a_start_value_changes_it_exactly_as_set_does(tmp_path, full_runs):
    fmu = full_runs[2]
    run_program(f"fmpy simulate {fmu} --stop-time {SMALL_STOP} --output-interval 0.001 "
                "--start-values controller.Lambda 5.5 --output-file r.csv", tmp_path)
    run_program(f"tora-cosim run --system {fmu.with_suffix('.ssp')} --algorithm jacobi --parameter-set jacobi "
                f"--set controller.Lambda=5.5 --stop-time {SMALL_STOP} --output j.csv --no-progress", tmp_path)
    changed = read_result(tmp_path / "r.csv")
    assert max(column_differences(changed, read_result(tmp_path / "j.csv")).values()) == 0.0
    default = full_runs[0].iloc[: len(changed)].reset_index(drop=True)
    assert max(column_differences(changed, default).values()) > 1e-3  # and it did change


def test_fmpy_validate_finds_no_problem(built, tmp_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built / FMU)) == []
    assert "No problems found" in run_program(f"fmpy validate {built / FMU}", tmp_path).stdout


def test_its_variables_are_those_of_the_nested_fmus(built):
    own = {v.name: v for v in read_model_description(built / FMU).modelVariables}
    expected = set()
    for instance, model in (("controller", "SsgfptController"), ("plant", "ToraPlant")):
        for v in read_model_description(built / f"{model}.fmu").modelVariables:
            if v.causality == "input":
                assert f"{instance}.{v.name}" not in own
                continue
            name = f"{instance}.{v.name}"
            expected.add(name)
            mine = own[name]
            assert (mine.type, mine.causality, mine.variability, mine.description, mine.min, mine.max, mine.unit) == \
                (v.type, v.causality, v.variability, v.description, v.min, v.max, v.unit), name
            if name != "controller.response_delay":
                assert mine.start == v.start, name
    assert set(own) == expected
    assert own["controller.response_delay"].start == "1"  # the Jacobi pairing


def test_it_carries_only_the_linux_library_and_no_stray_archive(built):
    with zipfile.ZipFile(built / FMU) as archive:
        names = archive.namelist()
        config = json.loads(archive.read("resources/container.json"))
    assert [n for n in names if n.startswith("binaries/")] == ["binaries/linux64/container_fmu.so"]
    assert not any(n.endswith(".zip") for n in names)
    assert "documentation/README.md" in names
    assert {c["name"] for c in config["components"]} == {"controller", "plant"}
    assert {entry["variableType"] for entry in config["variables"] + config["connections"]} <= {
        "Float64", "Int32", "Boolean"}


def test_the_container_library_rejects_fmpys_fmi2_connection_types(built, tmp_path):
    """The defect map_fmi2_type_names works around, observed: fmpy's writer puts the
    FMI 2 name into the connections, and the library refuses the file."""
    from fmpy.container_fmu import write_configuration
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, ModelDescription

    plant = read_model_description(built / "ToraPlant.fmu")
    variables = {v.name: v for v in plant.modelVariables}
    a = Component(name="a", filename=built / "ToraPlant.fmu", modelDescription=plant)
    b = Component(name="b", filename=built / "ToraPlant.fmu", modelDescription=plant)
    configuration = Configuration(
        parallelDoStep=False,
        modelDescription=ModelDescription(fmiVersion="2.0", modelName="x", instantiationToken="t",
                                          coSimulation=CoSimulation(fixedInternalStepSize=0.001)),
        components=[a, b], connections=[Connection(a, [variables["q1"]], b, [variables["Q1"]])], variableMappings={},
    )
    write_configuration(configuration, tmp_path / "container.json")
    assert json.loads((tmp_path / "container.json").read_text())["connections"][0]["variableType"] == "Real"

    broken = tmp_path / FMU
    with zipfile.ZipFile(built / FMU) as source, zipfile.ZipFile(broken, "w") as sink:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "resources/container.json":
                config = json.loads(data)
                for connection in config["connections"]:
                    connection["variableType"] = {"Float64": "Real", "Int32": "Integer"}[connection["variableType"]]
                data = json.dumps(config).encode()
            sink.writestr(item, data)
    completed = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "simulate", str(broken),
                                "--stop-time", "0.01", "--output-interval", "0.001"],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode != 0
    assert "unknown variant `Real`" in completed.stdout + completed.stderr


def test_the_workaround_fails_loudly_when_the_writer_is_fixed(tmp_path):
    from fmus.closed_loop import ContainerDefectChanged, _container_library, map_fmi2_type_names

    config = tmp_path / "container.json"
    config.write_text(json.dumps({"variables": [{"variableType": "Float64"}],
                                  "connections": [{"variableType": "Float64"}]}))
    with pytest.raises(ContainerDefectChanged, match="fixed upstream"):
        map_fmi2_type_names(config, _container_library())
    config.write_text(json.dumps({"variables": [], "connections": [{"variableType": "Real"}]}))
    fake_library = tmp_path / "container_fmu.so"
    fake_library.write_bytes(b"\x7fELF RealIntegerBoolean")
    with pytest.raises(ContainerDefectChanged, match="no longer lists"):
        map_fmi2_type_names(config, fake_library)
    map_fmi2_type_names(config, _container_library())
    assert json.loads(config.read_text())["connections"][0]["variableType"] == "Float64"


def test_tora_cosim_check_accepts_its_result_against_its_own_references(full_runs, tmp_path):
    from orchestrator.tora.cli import main

    fmu = full_runs[2]
    run_program(f"fmpy simulate {fmu} --stop-time 6 --output-interval 0.001 --output-file r.csv", tmp_path)
    assert main(["check", str(tmp_path / "r.csv"), "--model", fmu.stem, "--atol", "0"]) == 0
    run_program(f"fmpy simulate {fmu} --stop-time 6 --output-interval 0.001 --output-file p.csv "
                "--start-values plant.m 2.02", tmp_path)
    assert main(["check", str(tmp_path / "p.csv"), "--model", fmu.stem]) == 1


# -- other hosts -----------------------------------------------------------------------------


def run_libcosim(fmu: str, steps: int, columns: list[str]) -> np.ndarray:
    """libcosimpy with the FMU as its only slave: rows after steps 1..steps."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in nanoseconds
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="loop"))
    references = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    series = CosimObserver.create_time_series(buffer_size=steps + 1)
    execution.add_observer(series)
    for name in columns:
        series.start_time_series(index, references[name], CosimVariableType.REAL)
    assert execution.step(steps)
    rows = np.empty((steps, len(columns)))
    for j, name in enumerate(columns):
        _, numbers, values = series.time_series_real_samples(index, references[name], from_step=1, sample_count=steps)
        assert list(numbers) == list(range(1, steps + 1))
        rows[:, j] = values
    return rows


LIBCOSIM_COLUMNS = ["controller.Q1"] + [f"plant.{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


@pytest.mark.third_party
def test_libcosimpy_runs_it_bit_for_bit(full_runs, tmp_path):
    """In a subprocess of its own: libcosim loads the pythonfmu FMUs into its process."""
    steps = 30000
    completed = subprocess.run(
        [sys.executable, "-m", "tests.test_closed_loop_fmu", "libcosim", str(full_runs[2]), str(steps),
         str(tmp_path / "l.npy")], cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    rows = np.load(tmp_path / "l.npy")
    expected = full_runs[1][LIBCOSIM_COLUMNS].to_numpy()[1:]
    assert rows.shape == expected.shape and np.max(np.abs(rows - expected)) == 0.0


def _ecos_program(folder: Path) -> Path:
    """The wheel's ecos program, copied with the execute bit it lacks."""
    import importlib.util

    source = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / "ecos"
    target = folder / "ecos"
    target.write_bytes(source.read_bytes())
    target.chmod(0o755)
    return target


@pytest.mark.third_party
def test_the_ecos_program_runs_it(full_runs, tmp_path):
    """A native host with nothing set in the environment but the tbb library's folder
    (Ecos' own need): the nested pythonfmu FMUs find libpython through their shim."""
    fmu = full_runs[2]
    env = {**os.environ, "LD_LIBRARY_PATH": str(Path(sys.prefix) / "lib")}
    env.pop("LD_PRELOAD", None)
    completed = subprocess.run(
        [str(_ecos_program(tmp_path)), "simulate", "--path", str(fmu), "--stepSize", "0.001",
         "--stopTime", "1", "--noParallel"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    import pandas as pd

    frame = pd.read_csv(tmp_path / f"{fmu.stem}.csv", skipinitialspace=True)
    steps = frame["iterations"].to_numpy(dtype=int)
    for name in ("controller.Q1", "plant.q1", "plant.q2", "plant.q3"):
        column = next(c for c in frame.columns if c.startswith(f"instance::{name}["))
        expected = full_runs[1][name].to_numpy()[steps]
        assert np.max(np.abs(frame[column].to_numpy() - expected)) <= 1e-6  # its CSV prints 6 decimals


if __name__ == "__main__":
    _, fmu, steps, out = sys.argv[1:5]
    np.save(out, run_libcosim(fmu, int(steps), LIBCOSIM_COLUMNS))
