"""ToraClosedLoop.fmu: the closed loop as one FMU (fmpy's container), run by
``fmpy simulate``, libcosimpy and the ``ecos`` program as a user would run them.

Expectations come from outside the container: our master's Jacobi run of the SSP
(the same FMUs, a master of our own) and the nested FMUs' model descriptions."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

from fmpy import read_model_description

from tests.fmpy_cli import column_differences, read_result, run_program

FMU = "ToraClosedLoop.fmu"
SMALL_STOP = 3.0


def test_fmpy_simulate_gives_the_jacobi_run_bit_for_bit(closed_loop_fmu_runs):
    fmu_run, master_run, fmu = closed_loop_fmu_runs
    assert len(fmu_run) == 30001 and fmu_run["time"].iloc[0] == 0.0  # the row after initialization first
    differences = column_differences(fmu_run, master_run)
    outputs = {v.name for v in read_model_description(fmu).modelVariables if v.causality == "output"}
    assert set(differences) == outputs  # every output of the FMU is compared
    assert max(differences.values()) == 0.0, {c: d for c, d in differences.items() if d}


def test_a_start_value_changes_it_exactly_as_set_does(tmp_path, closed_loop_fmu_runs):
    fmu = closed_loop_fmu_runs[2]
    run_program(f"fmpy simulate {fmu} --stop-time {SMALL_STOP} --output-interval 0.001 "
                "--start-values controller.Lambda 5.5 --output-file r.csv", tmp_path)
    run_program(f"tora-cosim run --system {fmu.with_suffix('.ssp')} --algorithm jacobi --parameter-set jacobi "
                f"--set controller.Lambda=5.5 --stop-time {SMALL_STOP} --output j.csv --no-progress", tmp_path)
    changed = read_result(tmp_path / "r.csv")
    assert max(column_differences(changed, read_result(tmp_path / "j.csv")).values()) == 0.0
    default = closed_loop_fmu_runs[0].iloc[: len(changed)].reset_index(drop=True)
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


def test_tora_cosim_check_accepts_its_result_against_its_own_references(closed_loop_fmu_runs, tmp_path):
    from orchestrator.tora.cli import main

    fmu = closed_loop_fmu_runs[2]
    run_program(f"fmpy simulate {fmu} --stop-time 6 --output-interval 0.001 --output-file r.csv", tmp_path)
    assert main(["check", str(tmp_path / "r.csv"), "--model", fmu.stem, "--atol", "0"]) == 0
    run_program(f"fmpy simulate {fmu} --stop-time 6 --output-interval 0.001 --output-file p.csv "
                "--start-values plant.m 2.02", tmp_path)
    assert main(["check", str(tmp_path / "p.csv"), "--model", fmu.stem]) == 1


# -- other hosts -----------------------------------------------------------------------------


