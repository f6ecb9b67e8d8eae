"""Shared fixtures and the test tiers.

The project's FMUs and system file are built once per test session into a temporary
folder (integration tests always use freshly built FMUs).  Tiers are markers, set
here from what a test uses, so that ``pytest -m "not integration"`` is the fast loop:

* ``integration``: uses the built FMUs (the fixtures below) or builds FMUs itself;
* ``fmu_build``: builds FMUs (pythonfmu, a C compiler) into a temporary folder;
* ``third_party``: another vendor's master or FMU (set in those modules).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.fmpy_cli import read_result, run_program

#: Fixtures whose use makes a test an integration test (they build real FMUs).
BUILDING_FIXTURES = {"built", "system_file"}
#: Test modules that build FMUs of their own (helpers.pythonfmu_build, the native builds).
BUILDING_MODULES = {"test_native_plant", "test_fmi3_master", "test_robustness", "test_stepper", "test_swapping",
                    "test_third_party_masters", "test_vendor_fmus", "test_fmus", "test_pythonfmu_compat",
                    "test_native_hosts", "test_compromise_fmu", "test_reproduction_provenance",
                    "test_cross_check", "test_reliability_api", "test_reliability_sweep", "test_reliability_build"}


def pytest_collection_modifyitems(items) -> None:
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        builds = bool(BUILDING_FIXTURES & set(item.fixturenames)) or module in BUILDING_MODULES
        if builds:
            item.add_marker(pytest.mark.fmu_build)
            item.add_marker(pytest.mark.integration)
        if item.get_closest_marker("third_party"):
            item.add_marker(pytest.mark.integration)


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

    from fmus.native_build import find_compiler, fmpy_include_dir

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
