"""No path and no name crashes a host of our pythonfmu FMUs (issue: reliability III).

pythonfmu 0.7.0 reads a resource location by stripping "file://" and replacing every
"%20" by a space, and passes its log text as the logger's printf format (with the
"Fatal py exception" messages under a NULL category).  The loader shim works round
both (fmus/toolkit/pythonfmu_shim/shim.c); each test here crashed a host before it did."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.c_hosts import CASES, fmpy_values, run_host

PYTHONFMU_MODELS = ["ToraPlant", "SsgfptController", "CompromiseController"]
#: Folder names the OS allows that a URI must escape (and that pythonfmu alone misreads).
AWKWARD_FOLDERS = ["pct%20x", "a%2541b", "sp ace #1", "ünï%25", "%20", "bad\udcffname"]
#: A parameter each pythonfmu FMU refuses (set before initialization, refused at its exit).
REFUSED = {"ToraPlant": "m", "SsgfptController": "Lambda", "CompromiseController": "Lambda"}
FORMAT_NAME = "%s%s%s%s%n"


def _folder(tmp_path: Path, name: str) -> Path:
    return Path(os.fsdecode(os.path.join(os.fsencode(tmp_path), os.fsencode(name))))


@pytest.mark.parametrize("name", AWKWARD_FOLDERS, ids=lambda n: n.encode("utf-8", "surrogateescape").hex())
def test_a_c_host_runs_the_plant_unpacked_into_any_folder(built, native_host, tmp_path, name):
    """The URI escapes the folder ('%' as %25, a non-UTF-8 byte as %FF); the run is fmpy's."""
    sets, gets = CASES["ToraPlant"]
    completed = run_host(native_host, built / "ToraPlant.fmu", _folder(tmp_path, name) / "ToraPlant", sets, gets)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    values = [float(line.split()[1]) for line in completed.stdout.splitlines()[1:-1] if not line.startswith("log")]
    assert values == fmpy_values(built / "ToraPlant.fmu", sets, gets)


@pytest.mark.parametrize("model", PYTHONFMU_MODELS)
def test_fmpy_simulates_each_fmu_unpacked_into_a_folder_named_with_percent_20(built, tmp_path, model):
    folder = tmp_path / "pct%20x" / model
    with zipfile.ZipFile(built / f"{model}.fmu") as archive:
        archive.extractall(folder)
    completed = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "simulate", str(folder), "--stop-time", "0.05",
                                "--output-file", str(tmp_path / "out.csv")],
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stdout[-2000:] + completed.stderr[-2000:]
    assert len((tmp_path / "out.csv").read_text().splitlines()) > 10


@pytest.mark.parametrize("name", ["pct%20x", "a%2541b", "ünï #%20"])
def test_tora_cosim_runs_with_a_temp_folder_named_with_escapes(system_file, tmp_path, name):
    """The master unpacks the system and its FMUs into $TMPDIR."""
    temp = tmp_path / name
    temp.mkdir()
    completed = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system_file),
                                "--stop-time", "0.05", "--output", str(tmp_path / "r.csv")],
                               env=dict(os.environ, TMPDIR=str(temp)), capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr[-2000:]
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 1 + 51  # the header, t = 0 .. 0.05


@pytest.mark.parametrize("model", PYTHONFMU_MODELS)
def test_every_message_is_safe_as_a_format_and_has_a_category(built, native_host, tmp_path, model):
    """A C host that formats each message with its varargs (FMI 2.0 asks hosts to),
    logging on, an instance named with conversions, a refused value: the initialization
    fails with fmi2Fatal (exit 4), and every message arrives as written, with a category."""
    from fmpy import read_model_description

    description = read_model_description(built / f"{model}.fmu")
    categories = {category.name for category in description.logCategories}
    env = {"NATIVE_HOST_INSTANCE": FORMAT_NAME, "NATIVE_HOST_LOGGING": "1"}
    completed = run_host(native_host, built / f"{model}.fmu", tmp_path, {REFUSED[model]: -1.0}, [], env=env)
    assert completed.returncode == 4, completed.stdout + completed.stderr  # a failed call, not a signal
    logs = [line.split(" ", 3) for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert logs, completed.stdout
    assert all(category in categories for _, _, category, _ in logs), (logs, categories)
    refusal = [message for _, status, _, message in logs if status == "3"]
    assert refusal and refusal[0].startswith(f"{FORMAT_NAME}: {REFUSED[model]} = -1.0: must be > 0"), logs
    assert any(status == "4" and category == "logStatusFatal" for _, status, category, _ in logs), logs


def _renamed_plant(system_file: Path, target: Path, name: str) -> Path:
    """The system with its plant instance called ``name``."""
    with zipfile.ZipFile(system_file) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'"plant"', f'"{name}"'.encode())
            copy.writestr(item, data)
    return target


@pytest.mark.parametrize("name", ["%s%s%s%n", "pl%xx"])
def test_a_run_whose_plant_instance_is_named_with_conversions_reports_the_refusal(system_file, tmp_path, name):
    """Through fmpy's logger (a Python host): one line naming the instance as it is."""
    system = _renamed_plant(system_file, tmp_path / "renamed.ssp", name)
    completed = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system),
                                "--stop-time", "0.01", "--set", f"{name}.m=-1", "--output", str(tmp_path / "r.csv")],
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 2, completed.stderr[-2000:]
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{name}: " in lines[0] and "m = -1.0: must be > 0" in lines[0], lines


@pytest.mark.parametrize("model", ["ToraPlantNative", "SsgfptControllerNative"])
def test_the_native_fmus_log_safely_in_any_folder_too(built, native_host, tmp_path, model):
    """The same hostile host, folder and name for the C FMUs: a refusal, no crash."""
    from fmpy import read_model_description

    categories = {category.name for category in read_model_description(built / f"{model}.fmu").logCategories}
    refused = REFUSED[model.removesuffix("Native")]
    env = {"NATIVE_HOST_INSTANCE": FORMAT_NAME, "NATIVE_HOST_LOGGING": "1"}
    folder = _folder(tmp_path, "bad\udcff pct%20x #") / model
    completed = run_host(native_host, built / f"{model}.fmu", folder, {refused: -1.0}, [], env=env)
    assert completed.returncode == 4, completed.stdout + completed.stderr
    logs = [line.split(" ", 3) for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert logs and all(category in categories for _, _, category, _ in logs), (logs, categories)
    assert any(FORMAT_NAME in message and f"{refused} = -1" in message for *_, message in logs), logs


@pytest.mark.parametrize("name", ["pct%20x", "ünï %2541 #"])
def test_the_fmus_and_the_system_may_live_in_a_folder_named_with_escapes(built, system_file, tmp_path, name):
    """The FMU's own path: fmpy simulates the copied FMU, tora-cosim runs the copied system
    with the copied plant swapped in."""
    import shutil

    folder = tmp_path / name
    folder.mkdir()
    plant = Path(shutil.copy(built / "ToraPlant.fmu", folder / "ToraPlant.fmu"))
    system = Path(shutil.copy(system_file, folder / "ToraClosedLoop.ssp"))
    fmpy = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "simulate", str(plant), "--stop-time", "0.05",
                           "--output-file", str(tmp_path / "fmpy.csv")], capture_output=True, text=True, timeout=300)
    assert fmpy.returncode == 0, fmpy.stderr[-2000:]
    run = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system), "--plant",
                          str(plant), "--stop-time", "0.05", "--output", str(folder / "r.csv")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert len((folder / "r.csv").read_text().splitlines()) == 1 + 51


@pytest.mark.parametrize("model", PYTHONFMU_MODELS)
def test_a_wrong_guid_is_refused_with_one_message(built, native_host, tmp_path, model):
    """pythonfmu checks no GUID; the shim does, as the native FMUs do."""
    from tests.c_hosts import unpacked

    library, guid, resources, _ = unpacked(built / f"{model}.fmu", tmp_path)
    completed = subprocess.run([str(native_host), str(library), "{not-" + guid + "}", resources, "1", "0.001"],
                               env={}, capture_output=True, text=True, timeout=60)
    assert completed.returncode == 3, completed.stdout + completed.stderr  # NULL from fmi2Instantiate
    logs = [line for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert len(logs) == 1 and logs[0].startswith("log 3 logStatusError instance: wrong GUID"), logs
    assert model in logs[0] and guid in logs[0], logs
