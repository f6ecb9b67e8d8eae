"""`tora-cosim build` into one folder twice at once, and stopped at any moment: both
builds succeed, and an interrupted one leaves no FMU that looks complete and is not,
no part file and nothing in its temporary folder."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from fmus.build import FMU_FOLDER
from fmus.toolkit.reference_sets import REFERENCE_LAYER, REFERENCES_FOLDER, reference_files
from orchestrator.compilers import HOST_PLATFORM

CLI = [sys.executable, "-m", "orchestrator.tora.cli"]


#: The builds here are about locks, stops and what is left, not cross compilers (those:
#: tests/integration/test_cli.py, tests/fmu/test_platforms.py): host binaries only, half the time.
HOST_ONLY = ("--platforms", HOST_PLATFORM.tuple)


def _start_build(out: Path, scratch: Path) -> subprocess.Popen:
    scratch.mkdir(exist_ok=True)
    return subprocess.Popen([*CLI, "build", "--out", str(out), *HOST_ONLY], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"TMPDIR": str(scratch)})


def _assert_complete(fmu: Path) -> None:
    """An FMU of ours is complete when it is a sound archive with a model description
    and every committed reference file of its model under extra/."""
    with zipfile.ZipFile(fmu) as archive:
        assert archive.testzip() is None, fmu
        names = set(archive.namelist())
    assert "modelDescription.xml" in names, fmu
    root = FMU_FOLDER / fmu.stem / REFERENCES_FOLDER
    expected = {f"{REFERENCE_LAYER}/{path.relative_to(root).as_posix()}" for path in reference_files(FMU_FOLDER / fmu.stem)}
    assert expected, f"{fmu.stem} has no committed reference sets to check against"
    assert expected <= names, f"{fmu.name}: {len(expected - names)} reference files missing"


def test_two_builds_into_one_folder_at_once_both_succeed_with_complete_fmus(tmp_path):
    out = tmp_path / "build"
    builds = [_start_build(out, tmp_path / f"scratch{i}") for i in (1, 2)]
    results = [build.communicate(timeout=600) for build in builds]
    for build, (stdout, stderr) in zip(builds, results):
        assert build.returncode == 0, stderr
        assert "ToraClosedLoop.ssp" in stdout
    fmus = sorted(out.glob("*.fmu"))
    assert len(fmus) >= 4  # ToraPlant, the two controllers, ToraClosedLoop (+ the native ones)
    for fmu in fmus:
        _assert_complete(fmu)
    assert sorted(p.name for p in out.iterdir() if not p.name.endswith((".fmu", ".ssp"))) == [".build.lock", "fmi3"]
    for i in (1, 2):
        assert list((tmp_path / f"scratch{i}").iterdir()) == []


def _staged_fmus(out: Path) -> int:
    """FMUs written so far anywhere under out (in its staging folder or in out)."""
    return len([p for p in out.rglob("*.fmu") if p.is_file()])


#: When to stop the build: as soon as it wrote a temporary file; while the C compiler runs (its cc* files exist); after
#: its first FMU; when most FMUs are written (reference sets and closed loops under way).
MOMENTS = {
    "temporary files": lambda out, scratch: any(scratch.iterdir()) and any(p.is_file() for p in scratch.rglob("*")),
    "compiler": lambda out, scratch: any(scratch.rglob("cc*")),
    "first FMU": lambda out, scratch: _staged_fmus(out) >= 1,
    "most FMUs": lambda out, scratch: _staged_fmus(out) >= 5,
}


def _reached(moment, out: Path, scratch: Path) -> bool:
    """Whether the build got there (the folders change while they are looked at)."""
    try:
        return out.exists() and moment(out, scratch)
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("moment, signal_number", [
    ("temporary files", signal.SIGTERM), ("compiler", signal.SIGTERM),
    ("first FMU", signal.SIGTERM), ("most FMUs", signal.SIGTERM),
    ("first FMU", signal.SIGINT), ("first FMU", signal.SIGHUP),
])
def test_an_interrupted_build_leaves_nothing_half_written(tmp_path, moment, signal_number):
    out, scratch = tmp_path / "build", tmp_path / "scratch"
    build = _start_build(out, scratch)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and build.poll() is None and not _reached(MOMENTS[moment], out, scratch):
        time.sleep(0.005)
    assert build.poll() is None, "the build ended before the moment to stop it"
    build.send_signal(signal_number)
    _, stderr = build.communicate(timeout=60)
    assert build.returncode == 130, stderr
    assert re.fullmatch(rf"tora-cosim: interrupted( \(stopped by signal \w+\))?: the build in {re.escape(str(out))} "
                        "was not completed; nothing half-written is left", stderr.strip()), stderr
    for fmu in out.rglob("*.fmu"):
        _assert_complete(fmu)  # a build stopped during its last renames may have placed some
    assert [p for p in out.rglob("*") if p.name.endswith(".part") or p.is_dir()] == []
    assert list(scratch.iterdir()) == []


def test_a_build_stopped_while_waiting_for_another_one_leaves_the_folder_to_it(tmp_path):
    out = tmp_path / "build"
    first = _start_build(out, tmp_path / "scratch1")
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not list(out.glob(".tora-build-*")):  # it holds the lock
        time.sleep(0.005)
    (tmp_path / "scratch2").mkdir()
    with open(tmp_path / "second.err", "w") as errors:
        second = subprocess.Popen([*CLI, "build", "--out", str(out), *HOST_ONLY], stdout=subprocess.DEVNULL, stderr=errors,
                                  env=os.environ | {"TMPDIR": str(tmp_path / "scratch2")})
    message = f"another build is writing {out}: waiting for it"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and message not in (tmp_path / "second.err").read_text():
        time.sleep(0.01)
    assert message in (tmp_path / "second.err").read_text()
    second.send_signal(signal.SIGTERM)
    second.wait(timeout=60)
    assert second.returncode == 130
    assert first.wait(timeout=600) == 0
    assert list((tmp_path / "scratch2").iterdir()) == []
    for fmu in out.glob("*.fmu"):
        _assert_complete(fmu)


def test_what_a_sigkilled_build_left_is_removed_by_the_next_build(tmp_path):
    out, scratch = tmp_path / "build", tmp_path / "scratch"
    killed = _start_build(out, scratch)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and killed.poll() is None and not _reached(MOMENTS["first FMU"], out, scratch):
        time.sleep(0.005)
    killed.send_signal(signal.SIGKILL)
    killed.communicate(timeout=60)
    assert list(out.glob(".tora-build-*")) and list(scratch.iterdir())  # its staging and temporary folders
    build = _start_build(out, scratch)
    _, stderr = build.communicate(timeout=600)
    assert build.returncode == 0, stderr
    assert list(scratch.iterdir()) == []
    assert sorted(p.name for p in out.iterdir() if not p.name.endswith((".fmu", ".ssp"))) == [".build.lock", "fmi3"]
    for fmu in out.glob("*.fmu"):
        _assert_complete(fmu)
