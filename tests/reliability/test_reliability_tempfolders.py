"""What a SIGKILLed or crashed process leaves in the temporary folder is removed by the
next one (orchestrator/tempfolders.py), and a live process's folders never are."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from orchestrator.tempfolders import STAMPED, make_temp_folder, owner_stamp, sweep_up
from tests.paths import ROOT

CLI = [sys.executable, "-m", "orchestrator.tora.cli"]


def _folder_of_a_dead_process(scratch: Path, megabytes: int = 0) -> Path:
    """A stamped folder made by a child process that then ended without cleaning up."""
    code = ("import os, sys; from orchestrator.tempfolders import make_temp_folder; f = make_temp_folder('tora-fmu-');"
            f" (f / 'data').write_bytes(bytes({megabytes} * 1024 * 1024)); print(f); sys.stdout.flush(); os._exit(0)")
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                               env=os.environ | {"TMPDIR": str(scratch)}, check=True)
    return Path(completed.stdout.strip())


def test_sweep_up_removes_only_the_folders_of_processes_that_are_gone(tmp_path):
    dead = _folder_of_a_dead_process(tmp_path)
    live = make_temp_folder("tora-ssp-", dir=tmp_path)
    pid, start, namespace = (int(group) for group in STAMPED.match(live.name).groups())
    reused = tmp_path / f"tora-fmu-p{pid}s{start + 1}n{namespace}-reused"  # this PID, an earlier process
    foreign = tmp_path / f"tora-fmu-p{dead_pid(dead)}s1n{namespace + 1}-foreign"  # another PID namespace
    unstamped = tmp_path / "tora-fmu-abcdefgh"
    for folder in (reused, foreign, unstamped):
        folder.mkdir()
    link = tmp_path / f"tora-fmu-p{dead_pid(dead)}s1n{namespace}-link"
    link.symlink_to(live)
    assert sweep_up(tmp_path)[0] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (live, foreign, unstamped, link))
    assert owner_stamp() == f"p{pid}s{start}n{namespace}"


def dead_pid(folder: Path) -> int:
    return int(STAMPED.match(folder.name).group(1))


def _start_run(system_file: Path, scratch: Path, output: Path, stop_time: str = "30") -> subprocess.Popen:
    return subprocess.Popen([*CLI, "run", "--system", str(system_file), "--stop-time", stop_time, "--output",
                             str(output)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=os.environ | {"TMPDIR": str(scratch)})


def _wait_until_stepping(process: subprocess.Popen, output: Path) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None and not (output.exists()
                                                                         and output.stat().st_size > 10_000):
        time.sleep(0.005)
    assert process.poll() is None, process.communicate()[1]


def _kill_a_run(system_file: Path, scratch: Path, output: Path) -> list[str]:
    """SIGKILL a run mid-way; returns what it left in scratch."""
    before = set(os.listdir(scratch))
    run = _start_run(system_file, scratch, output)
    _wait_until_stepping(run, output)
    run.send_signal(signal.SIGKILL)
    run.wait(timeout=30)
    left = sorted(set(os.listdir(scratch)) - before)
    assert any(name.startswith("orchestrator-ssp-") for name in left) and any(name.startswith("orchestrator-fmu-") for name in left)
    return left


def _short_run(system_file: Path, scratch: Path, output: Path) -> str:
    completed = subprocess.run([*CLI, "run", "--system", str(system_file), "--stop-time", "0.05", "--output",
                                str(output)], capture_output=True, text=True, timeout=300,
                               env=os.environ | {"TMPDIR": str(scratch)})
    assert completed.returncode == 0, completed.stderr
    return completed.stderr


def test_after_a_sigkilled_run_the_next_run_leaves_the_temporary_folder_as_it_was(system_file, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    (scratch / "someone-elses.txt").write_text("kept")
    (scratch / "tora-fmu-unstamped").mkdir()  # not ours to judge: no owner in the name
    before = sorted(os.listdir(scratch))
    _kill_a_run(system_file, scratch, tmp_path / "killed.csv")
    _short_run(system_file, scratch, tmp_path / "next.csv")
    assert sorted(os.listdir(scratch)) == before


def test_a_live_runs_folders_are_never_removed(system_file, tmp_path):
    """A killed run, a live one, and a third that sweeps up: only the killed run's go."""
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    killed = _kill_a_run(system_file, scratch, tmp_path / "killed.csv")
    live_output = tmp_path / "live.csv"
    live = _start_run(system_file, scratch, live_output)
    try:
        _wait_until_stepping(live, live_output)
        live_folders = sorted(set(os.listdir(scratch)) - set(killed))
        assert any(name.startswith("orchestrator-ssp-") for name in live_folders)
        _short_run(system_file, scratch, tmp_path / "third.csv")
        assert sorted(os.listdir(scratch)) == live_folders
        size = live_output.stat().st_size
        time.sleep(0.5)
        assert live.poll() is None and live_output.stat().st_size > size  # still stepping
    finally:
        live.send_signal(signal.SIGTERM)
        _, err = live.communicate(timeout=60)
    assert live.returncode == 130, err
    assert os.listdir(scratch) == []


def test_freeing_much_is_said_in_one_line(system_file, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    _folder_of_a_dead_process(scratch, megabytes=11)
    stderr = _short_run(system_file, scratch, tmp_path / "r.csv")
    assert re.fullmatch(rf"WARNING removed 1 temporary folder of ended processes from {re.escape(str(scratch))} "
                        r"\(12 MB\)", stderr.strip()), stderr
    assert os.listdir(scratch) == []
