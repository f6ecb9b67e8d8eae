"""``--system native``: the all-native system of the user cache, for run, sweep and the
API, with the pythonfmu system's trajectory."""

from __future__ import annotations

import shutil

import pytest

from orchestrator.api import simulate
from orchestrator.tora import system as tora_system
from orchestrator.tora.cli import main


@pytest.fixture
def cache(built, tmp_path, monkeypatch):
    """A user cache that already holds this session's build (stamped with the sources)."""
    folder = tmp_path / "cache" / "build"
    shutil.copytree(built, folder)
    (folder / "sources.sha256").write_text(tora_system._sources_digest() + "\n")
    monkeypatch.setattr(tora_system, "default_cache", lambda: folder)
    return folder


def test_the_shorthand_names_the_native_system_of_the_cache(cache):
    assert tora_system.resolve_system("native") == cache / "ToraClosedLoopNative.ssp"
    assert tora_system.resolve_system(None) == cache / "ToraClosedLoop.ssp"


def test_a_file_named_native_is_taken_as_a_file(cache, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "native").write_bytes(b"")
    assert tora_system.resolve_system("native").resolve() == tmp_path / "native"


def test_the_native_system_runs_the_pythonfmu_trajectory(cache):
    columns = ["plant.q1", "plant.q2", "plant.q3", "controller.Q1"]
    native = simulate("native", stop_time=2.5)
    python = simulate(None, stop_time=2.5)
    assert (native[columns].to_numpy() == python[columns].to_numpy()).all()


def test_run_takes_the_shorthand(cache, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["run", "--system", "native", "--stop-time", "1", "--output", str(out), "--no-progress"]) == 0
    assert "1000 steps" in capsys.readouterr().out
    lines = out.read_text().splitlines()
    assert len(lines) == 1002 and lines[0].startswith('"time"')
