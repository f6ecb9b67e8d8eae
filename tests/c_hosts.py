"""Running an FMU outside Python: in the suite's C host (tests/data/native_host.c, built by the
native_host fixture) and in Ecos' command-line program; what fmpy reads from the same FMU, to compare."""

from __future__ import annotations

import importlib.util
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

STEPS = 300
STEP = 0.001


def unpacked(fmu: Path, folder: Path) -> tuple[Path, str, str, dict[str, int]]:
    """(shim library, GUID, resource URI, value references by name) of an extracted FMU."""
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    description = read_model_description(fmu)
    library = folder / "binaries" / "linux64" / f"{description.coSimulation.modelIdentifier}.so"
    references = {v.name: v.valueReference for v in description.modelVariables}
    return library, description.guid, (folder / "resources").as_uri(), references


def run_host(host: Path, fmu: Path, folder: Path, sets: dict[str, float], gets: list[str], env=None, uri=None):
    library, guid, resources, vr = unpacked(fmu, folder)
    resources = resources if uri is None else uri(folder / "resources")
    arguments = [f"{vr[name]}={value!r}" for name, value in sets.items()] + [str(vr[name]) for name in gets]
    return subprocess.run(
        [str(host), str(library), guid, resources, str(STEPS), repr(STEP), *arguments],
        env={**temporary_folder_environment(), **(env or {})}, capture_output=True, text=True, timeout=120,
    )


def temporary_folder_environment() -> dict[str, str]:
    """TMPDIR of the test session (tests/conftest.py), for a child started with an environment
    of its own: what it leaves behind stays inside pytest's folder."""
    return {"TMPDIR": tempfile.gettempdir()}


def ecos_environment() -> dict[str, str]:
    """What Ecos' program needs and no more: the tbb wheel's lib folder (its libtbb.so.12), and
    the session's TMPDIR, where it leaves one ecos_ssp_* folder per SSP it loads."""
    return {"LD_LIBRARY_PATH": str(Path(sys.prefix) / "lib"), **temporary_folder_environment()}


def fmpy_values(fmu: Path, sets: dict[str, float], gets: list[str]) -> list[float]:
    """The same run in fmpy (a Python host), values after STEPS steps."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(fmu), stop_time=STEPS * STEP, output_interval=STEP, start_values=sets, output=gets)
    assert len(result) == STEPS + 1
    return [float(result[name][-1]) for name in gets]


CASES = {
    # The plant under a constant torque; the controller open loop from rest.
    "ToraPlant": ({"Q1": 1.0}, ["q1", "q2", "q3", "dq1", "ddq3"]),
    "SsgfptController": ({"Lambda": 5.0}, ["Q1", "qN1", "qN2", "ddq_des", "ddq_deformed"]),
}


def ecos_program(folder: Path) -> Path:
    """The wheel's ecos binary (shipped without the execute bit), copied and made executable."""
    spec = importlib.util.find_spec("ecospy")  # importing ecospy would need libtbb already
    source = Path(spec.origin).parent / "binaries" / "ecos"
    target = folder / "ecos"
    shutil.copy(source, target)
    target.chmod(target.stat().st_mode | stat.S_IXUSR)
    return target
