"""Each FMU reproducible alone: its committed reference sets, run with ``fmpy simulate``
exactly as their readmes say, the FMI cross-check layout, and ``tora-cosim check``
on a single FMU's result."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fmus.build import FMU_FOLDER
from fmus.toolkit.reference_sets import REFERENCE_LAYER, reference_files
from orchestrator.compilers import HOST_PLATFORM
from orchestrator.tora.cli import main
from orchestrator.tora.constants import MODES
from orchestrator.tora.references import (
    OPEN_LOOP_MODE,
    OPEN_LOOP_MODELS,
    OPEN_LOOP_SCENARIO,
    REFERENCE_MODELS,
    reference_folder,
)
from orchestrator.tora.scenarios import OVERRIDES as SCENARIOS
from tests.fmpy_cli import column_differences, finish_program, read_result, run_program, start_program

SETS = [(m.name, s, mode) for m in REFERENCE_MODELS for s in SCENARIOS for mode in MODES]
SETS += [(model, OPEN_LOOP_SCENARIO, OPEN_LOOP_MODE) for model in OPEN_LOOP_MODELS]


def readme_command(readme: Path) -> str:
    """The fenced command of a reference set's readme that reproduces it (the first;
    an open-loop set's readme adds the Model Exchange commands)."""
    blocks = re.findall(r"^```\n(.*?)\n```$", readme.read_text(), flags=re.S | re.M)
    assert len(blocks) == (2 if OPEN_LOOP_SCENARIO in readme.parts else 1), readme
    return blocks[0]


@pytest.fixture(scope="module")
def checkout(built, tmp_path_factory) -> Path:
    """A folder laid out as a source checkout after 'tora-cosim build': out/ and fmus/."""
    root = tmp_path_factory.mktemp("checkout")
    (root / "out").symlink_to(built, target_is_directory=True)
    (root / "fmus").symlink_to(FMU_FOLDER, target_is_directory=True)
    return root


@pytest.fixture(scope="module")
def reproductions(checkout, tmp_path_factory) -> dict[tuple[str, str, str], Path]:
    """Every set's readme command, run as a user would (all at once: they take about a
    second each, mostly starting Python); the folder each one ran in."""
    folders, processes = {}, []
    for model, scenario, mode in SETS:
        work = tmp_path_factory.mktemp(f"{model}-{scenario}-{mode}")
        for name in ("out", "fmus"):
            (work / name).symlink_to(checkout / name, target_is_directory=True)
        command = readme_command(reference_folder(FMU_FOLDER, model, scenario, mode) / "README.md")
        assert command.startswith(f"fmpy simulate out/{model}.fmu ")
        folders[(model, scenario, mode)] = work
        processes.append(start_program(command, work))
    for process in processes:
        finish_program(process)
    return folders


@pytest.mark.parametrize("model, scenario, mode", SETS)
def test_the_fmu_alone_reproduces_its_reference_set_exactly(reproductions, model, scenario, mode):
    reference = read_result(reference_folder(FMU_FOLDER, model, scenario, mode) / f"{model}_ref.csv")
    result = read_result(reproductions[(model, scenario, mode)] / f"{model}_out.csv")
    differences = column_differences(result, reference)
    assert set(differences) == set(reference.columns) - {"time"}
    assert max(differences.values()) == 0.0, {c: d for c, d in differences.items() if d}


@pytest.mark.parametrize("model, scenario, mode", SETS)
def test_reference_files_keep_the_cross_check_size_limit(model, scenario, mode):
    folder = reference_folder(FMU_FOLDER, model, scenario, mode)
    has_inputs = next(m for m in REFERENCE_MODELS if m.name == model).instance is not None
    suffixes = ("_ref.csv", "_ref.opt") + (("_in.csv",) if has_inputs else ())
    for suffix in suffixes:
        path = folder / f"{model}{suffix}"
        assert path.exists() and 0 < path.stat().st_size <= 1_000_000, path


def test_the_plant_saw_the_torque_of_each_cycle_over_that_cycle():
    """The plant's Q1 over [t_k, t_k + h] is the controller's output of cycle k, which the
    controller's own set lists at t_{k+1} (its outputs after its step k)."""
    for scenario in SCENARIOS:
        for mode in MODES:
            plant = pd.read_csv(reference_folder(FMU_FOLDER, "ToraPlant", scenario, mode) / "ToraPlant_in.csv")
            controller = pd.read_csv(
                reference_folder(FMU_FOLDER, "SsgfptController", scenario, mode) / "SsgfptController_ref.csv")
            assert np.array_equal(plant["Q1"].to_numpy()[:-1], controller["Q1"].to_numpy()[1:])
            assert (plant[["Q2", "Q3"]].to_numpy() == 0.0).all()
            state = pd.read_csv(reference_folder(FMU_FOLDER, "ToraPlant", scenario, mode) / "ToraPlant_ref.csv")
            inputs = pd.read_csv(
                reference_folder(FMU_FOLDER, "SsgfptController", scenario, mode) / "SsgfptController_in.csv")
            assert np.array_equal(inputs[["q1", "q2", "q3", "dq1", "dq2", "dq3"]].to_numpy(),
                                  state[["q1", "q2", "q3", "dq1", "dq2", "dq3"]].to_numpy())


@pytest.mark.parametrize("model", [m.name for m in REFERENCE_MODELS])
def test_each_fmu_ships_its_reference_sets(built, model):
    files = reference_files(FMU_FOLDER / model)
    open_loop = 1 if model in OPEN_LOOP_MODELS else 0  # the plants' hanging-beam set
    assert len([f for f in files if f.name == f"{model}_ref.csv"]) == len(SCENARIOS) * len(MODES) + open_loop
    with zipfile.ZipFile(built / f"{model}.fmu") as archive:
        for path in files:
            name = f"{REFERENCE_LAYER}/{path.relative_to(FMU_FOLDER / model / 'references').as_posix()}"
            assert archive.read(name) == path.read_bytes(), name
        assert f"{REFERENCE_LAYER}/fmi-ls-manifest.xml" in archive.namelist()


def test_build_writes_a_cross_check_repository_fmpy_finds_valid(tmp_path):
    from fmpy.cross_check.validate_vendor_repo import validate_repo

    repository = tmp_path / "xc"
    # host binaries only: the repository is checked on this host (cross binaries: tests/fmu/test_platforms.py)
    assert main(["build", "--out", str(tmp_path / "build"), "--cross-check", str(repository),
                 "--platforms", HOST_PLATFORM.tuple]) == 0
    fmu_count, result_count, problems = validate_repo(str(repository))
    # the sensors' sets need start values, which cross-check tools do not set: they stay out
    checked = [model for model in REFERENCE_MODELS if not model.parameters]
    assert problems == [] and fmu_count == len(checked) == len(REFERENCE_MODELS) - 2 and result_count == 0
    for model in checked:
        folder = next(repository.glob(f"fmus/2.0/cs/linux64/tora-cosim/*/{model.name}"))
        assert (folder / f"{model.name}.fmu").exists() and (folder / "README.md").exists()
    # the readme's command, run in the model's folder, reproduces the reference there
    folder = next(repository.glob("fmus/2.0/cs/linux64/tora-cosim/*/SsgfptController"))
    run_program(readme_command(folder / "README.md"), folder)
    differences = column_differences(read_result(folder / "SsgfptController_out.csv"),
                                     read_result(folder / "SsgfptController_ref.csv"))
    assert max(differences.values()) == 0.0


@pytest.fixture(scope="module")
def single_results(checkout, tmp_path_factory):
    """The plant and the controller alone under fmpy simulate (independent, non_adaptive),
    and the plant with a perturbed mass."""
    out = tmp_path_factory.mktemp("single")
    for name in ("out", "fmus"):
        (out / name).symlink_to(checkout / name, target_is_directory=True)
    for model in ("ToraPlant", "SsgfptController"):
        run_program(readme_command(reference_folder(FMU_FOLDER, model, "independent", "non_adaptive") / "README.md"),
                    out)
    command = readme_command(reference_folder(FMU_FOLDER, "ToraPlant", "near-consistent", "adaptive") / "README.md")
    run_program(command.replace("ToraPlant_out.csv", "perturbed.csv") + " --start-values m 2.02", out)
    return out


def test_check_accepts_a_single_fmus_result(single_results, capsys):
    out = single_results
    assert main(["check", str(out / "SsgfptController_out.csv"), "--atol", "0"]) == 0  # scenario, mode read from it
    assert "non_adaptive/SsgfptController_ref.csv: PASS" in capsys.readouterr().out
    assert main(["check", str(out / "ToraPlant_out.csv"), "--scenario", "independent", "--mode", "non_adaptive",
                 "--atol", "0"]) == 0
    # the same result against another scenario's set, and a perturbed plant, fail
    assert main(["check", str(out / "ToraPlant_out.csv"), "--scenario", "near-consistent", "--mode",
                 "non_adaptive"]) == 1
    assert main(["check", str(out / "perturbed.csv"), "--model", "ToraPlant", "--scenario", "near-consistent",
                 "--mode", "adaptive"]) == 1
    reference = reference_folder(FMU_FOLDER, "ToraPlant", "independent", "non_adaptive") / "ToraPlant_ref.csv"
    assert main(["check", str(out / "ToraPlant_out.csv"), "--reference", str(reference), "--atol", "0"]) == 0


def test_check_says_what_it_cannot_tell_from_a_plant_result(single_results, capsys):
    assert main(["check", str(single_results / "ToraPlant_out.csv")]) == 2
    assert "give --scenario" in capsys.readouterr().err
