"""Shared fixtures and the test tiers.

The project's FMUs and system file are built once per test session into a temporary
folder (integration tests always use freshly built FMUs).  A test's tier is the folder
it lives in; the markers are set here from that folder, never by hand, so that
``pytest -m "not integration"`` is the fast loop (tests/unit) and ``-m "not third_party"``
the suite without other vendors' tools:

* ``tests/unit``: no marker: in this process, no FMU built, no child process to kill;
* ``tests/fmu``: ``fmu_build``, ``integration``: the FMUs themselves, built here;
* ``tests/integration``: ``integration``: the master, the CLI and sweeps on built FMUs;
* ``tests/third_party``: ``third_party``, ``integration``: another vendor's master or FMU;
* ``tests/reliability``: ``reliability``, ``integration``: faults, signals, kills, bad input
  on built FMUs, resource limits;
* ``tests/reproduction``: ``reproduction``, ``integration``: the paper's claims and figures.

A unit test that uses a fixture that builds FMUs fails the collection (one line naming
it), and so does a marker set by hand that its folder does not give: the tiers cannot
rot silently.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

from tests.fmpy_cli import read_result, run_program

#: tests/<folder> -> the markers of its tier.
TIERS: dict[str, tuple[str, ...]] = {
    "unit": (),
    "fmu": ("fmu_build", "integration"),
    "integration": ("integration",),
    "third_party": ("third_party", "integration"),
    "reliability": ("reliability", "integration"),
    "reproduction": ("reproduction", "integration"),
}
TIER_MARKERS = {marker for markers in TIERS.values() for marker in markers}
#: Fixtures that build real FMUs (directly or through another of them): never in tests/unit.
BUILDING_FIXTURES = {"built", "system_file", "reproduction", "closed_loop_fmu_runs"}
HERE = Path(__file__).resolve().parent
#: What a whole run of the suite needs free where pytest keeps its temporary folders (2.6 GB
#: at its peak in a CI run, measured; a run on a fuller disk fails in hundreds of places at once).
FREE_SPACE_NEEDED = 4 * 2**30


def free_space_problem(folder: Path, needed: int = FREE_SPACE_NEEDED) -> str | None:
    """Why the suite cannot run with its temporary folders in folder (one line), or None."""
    free = shutil.disk_usage(folder).free
    if free >= needed:
        return None
    return f"{folder}: {free / 2**30:.1f} GiB free, the test suite needs {needed / 2**30:.0f} GiB for its temporary folders"


def pytest_sessionstart(session) -> None:
    """Refuse to start on a disk without room for the run: one line, instead of a wall of
    'No space left on device' errors half-way through."""
    if problem := free_space_problem(Path(tempfile.gettempdir())):
        raise pytest.UsageError(problem)


@pytest.fixture(scope="session", autouse=True)
def session_temporary_folder(tmp_path_factory):
    """Every temporary file of the run inside pytest's own folder, which it removes after a
    green run (pyproject.toml: tmp_path_retention_policy): ours, fmpy's and pythonfmu's, and
    what child processes leave behind (Ecos keeps one ecos_ssp_* folder per SSP it loads,
    a killed child keeps its own)."""
    folder = tmp_path_factory.mktemp("tmp")
    patch = pytest.MonkeyPatch()
    patch.setenv("TMPDIR", str(folder))
    patch.setattr(tempfile, "tempdir", str(folder))
    yield folder
    patch.undo()


def tier_of(path: Path) -> str | None:
    """The tier folder a test file lives in (None outside tests/<tier>/)."""
    parts = Path(path).resolve().relative_to(HERE).parts
    return parts[0] if len(parts) > 1 and parts[0] in TIERS else None


def tier_problem(path: Path, nodeid: str, fixtures: set[str], markers: set[str]) -> str | None:
    """Why a test is not where its tier says (one line), or None."""
    tier = tier_of(path)
    if tier is None:
        return f"{nodeid.split('::')[0]}: a test file lives in one of the tier folders tests/{{{','.join(TIERS)}}}"
    if extra := sorted((markers & TIER_MARKERS) - set(TIERS[tier])):
        return f"{nodeid}: marked {', '.join(extra)} by hand, which tests/{tier} is not: move it to its tier's folder"
    if tier == "unit" and (building := sorted(BUILDING_FIXTURES & fixtures)):
        return (f"{nodeid}: a unit test uses {', '.join(building)}, which builds FMUs: "
                "move it to tests/fmu or tests/integration")
    return None


def pytest_collection_modifyitems(items) -> None:
    problems = {}
    for item in items:
        markers = {mark.name for mark in item.iter_markers()}
        if problem := tier_problem(item.path, item.nodeid, set(item.fixturenames), markers):
            problems.setdefault(problem, None)
            continue
        for marker in TIERS[tier_of(item.path)]:
            item.add_marker(marker)
    if problems:
        raise pytest.UsageError("the test tiers (tests/conftest.py):\n" + "\n".join(problems))


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """A folder with ToraPlant.fmu, SsgfptController.fmu and ToraClosedLoop.ssp."""
    from orchestrator.tora.system import build_default_system

    out = tmp_path_factory.mktemp("build")
    build_default_system(out)
    return out


@pytest.fixture(scope="session")
def system_file(built) -> Path:
    return built / "ToraClosedLoop.ssp"


@pytest.fixture(scope="session")
def native_host(tmp_path_factory) -> Path:
    """tests/data/native_host.c, a minimal native FMI 2.0 host, compiled against fmpy's
    FMI 2.0 headers (a failing compile fails the tests that need it)."""
    import subprocess

    from fmus.toolkit.native_build import find_compiler, fmpy_include_dir

    binary = tmp_path_factory.mktemp("host") / "native_host"
    source = Path(__file__).resolve().parent / "data" / "native_host.c"
    command = [*find_compiler(None), "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{fmpy_include_dir()}",
               str(source), "-o", str(binary), "-ldl"]
    completed = subprocess.run(command, capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    return binary


@pytest.fixture(scope="session")
def reproduction(system_file, tmp_path_factory):
    """``tora-cosim reproduce`` of every scenario, 30 s each: (results folder, metrics per scenario)."""
    from orchestrator.tora.reproduce import reproduce

    out = tmp_path_factory.mktemp("results")
    return out, reproduce(out, 30.0, system_file, progress=False)


@pytest.fixture(scope="session", params=["ToraClosedLoop", "ToraClosedLoopNative"])
def closed_loop_fmu_runs(request, built, tmp_path_factory):
    """30 s at 1 ms: fmpy simulate on the FMU and tora-cosim run on its SSP (Jacobi);
    the pythonfmu closed loop and the one of the native FMUs (tests/fmu/test_closed_loop_fmu.py,
    tests/third_party/test_closed_loop_fmu_hosts.py)."""
    name = request.param
    out = tmp_path_factory.mktemp(name)
    run_program(f"fmpy simulate {built / name}.fmu --stop-time 30 --output-interval 0.001 --output-file r.csv", out)
    run_program(f"tora-cosim run --system {built / name}.ssp --algorithm jacobi --parameter-set jacobi "
                "--output j.csv --no-progress", out)
    return read_result(out / "r.csv"), read_result(out / "j.csv"), built / f"{name}.fmu"
