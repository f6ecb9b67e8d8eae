"""Outputs that cannot be corrupted: whole lines under SIGKILL, one writer per file,
disk full as one line, no leaked descriptor (the writer's cases that need no child
process or mount: tests/unit/test_csv_writer.py)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrator.csvfile import CsvWriter
from orchestrator.protocol import OutputFailed
from tests.result_files import assert_whole_rows

#: Writers that spend their time inside write(2), each killed at a random moment: the
#: rows (of varying length) are formatted once; each forked child hands them to its
#: writer's batches again and again (about 1.5 MB a write) until the parent kills it.
KILLER = r"""
import os, random, signal, sys, time, numpy as np
from orchestrator.csvfile import CsvWriter
folder, batch, count, wanted = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[5])
random.seed(int(sys.argv[4]))
rng = np.random.default_rng(int(sys.argv[4]))
columns = [f"x.v{i}" for i in range(12)] + ["x.k"]
format_ = ",".join(["%r"] * 13 + ["%d"]) + "\n"
rows = [format_ % (step * 1e-3, *(rng.standard_normal(12) * 10.0 ** rng.integers(-300, 300, 12)).tolist(), step)
        for step in range(batch)]
inside = attempt = 0
while inside < wanted and attempt < count:  # until enough kills landed inside a write
    path = f"{folder}/killed_{attempt}.csv"
    ready, go = os.pipe()
    pid = os.fork()
    if pid == 0:
        writer = CsvWriter(path, batch_rows=10**9, flush_seconds=1e9)
        writer.started(columns, ["Real"] * 12 + ["Integer"], 0.0, np.zeros(13), 10**9)
        writer.flush()
        os.write(go, b"x")
        while True:
            writer._pending.extend(rows)
            writer.flush()
    os.read(ready, 1)
    time.sleep(random.uniform(0.0, 0.04))
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    os.close(ready)
    os.close(go)
    with open(path, "rb") as stream:
        inside += (stream.read().count(b"\n") - 1) % batch != 0  # a kill between writes leaves whole batches
    attempt += 1
print("done", attempt, inside)
"""


def _kill_writers(folder: Path, count: int, batch: int, wanted: int, script: str = KILLER) -> tuple[int, int, int]:
    """Kill writers until ``wanted`` kills landed inside a write (at most ``count``):
    (writers killed, kills inside a write, files that end inside a row)."""
    completed = subprocess.run([sys.executable, "-c", script, str(folder), str(batch), str(count), "12", str(wanted)],
                               capture_output=True, text=True, timeout=300)
    word, attempts, inside = completed.stdout.split()
    assert word == "done", completed.stderr
    torn = sum(not path.read_bytes().endswith(b"\n") for path in folder.glob("killed_*.csv"))
    return int(attempts), int(inside), torn


def test_sigkill_at_random_moments_never_leaves_a_torn_line(tmp_path):
    """Writers killed at random moments until 15 kills landed inside a multi-megabyte
    write: no torn line.  The control, the same kills without the page placement (one
    page as large as the file), tears lines: the kernel really stops a write at a page."""
    (tmp_path / "placed").mkdir()
    # At most 1500 writers: on a quiet machine about 300 are needed, under load (most
    # kills then land between writes) several times as many; the loop stops at 15.
    attempts, inside, torn = _kill_writers(tmp_path / "placed", 1500, 5_000, 15)
    assert torn == 0
    assert inside == 15, (attempts, inside)  # the test really exercised kills inside a write
    for path in (tmp_path / "placed").glob("killed_*.csv"):
        assert_whole_rows(path.read_bytes(), 14, parse=False)
    (tmp_path / "control").mkdir()
    unplaced = KILLER.replace("flush_seconds=1e9)", "flush_seconds=1e9, page_size=1 << 62)")
    assert unplaced != KILLER
    _, inside, torn = _kill_writers(tmp_path / "control", 1500, 5_000, 5, unplaced)
    assert inside == 5 and torn > 0


def _small_tmpfs(tmp_path: Path) -> Path | None:
    """A 64 kB tmpfs (root only); None where mounting is not allowed."""
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    return folder if mounted.returncode == 0 else None


def test_a_full_disk_ends_the_run_with_one_line_and_only_complete_rows(tmp_path):
    folder = _small_tmpfs(tmp_path)
    if folder is None:
        target = Path("/dev/full")  # without mount rights: the device that is always full
    else:
        target = folder / "full.csv"
    try:
        writer = CsvWriter(target, batch_rows=100)
        writer.started(["a.x", "a.k"], ["Real", "Integer"], 0.0, np.zeros(2), 10**6)
        values = np.zeros(2)
        with pytest.raises(OutputFailed, match="No space left on device; the .* rows before are complete") as caught:
            for step in range(1, 10**6):
                values[:] = (step / 7.0, step)
                writer.stepped(step, step * 1e-3, values)
        assert "\n" not in str(caught.value)
        writer.finished(caught.value)
        if folder is not None:
            data = target.read_bytes()
            assert len(data) > 30_000 and assert_whole_rows(data, 3) == writer.rows_written
    finally:
        if folder is not None:
            subprocess.run(["umount", str(folder)], check=True)


def test_the_cli_refuses_an_output_that_is_an_input_of_the_run(system_file, tmp_path, capsys):
    from orchestrator.tora.cli import main

    copy = tmp_path / "system.ssp"
    copy.write_bytes(system_file.read_bytes())
    code = main(["run", "--system", str(copy), "--stop-time", "0.01", "--output", str(copy)])
    err = capsys.readouterr().err
    assert code == 2 and "that is an input of the run" in err and len(err.splitlines()) == 1
    assert copy.read_bytes() == system_file.read_bytes()


def test_two_cli_runs_into_one_file_the_second_is_refused(system_file, tmp_path):
    out = tmp_path / "one.csv"
    cli = [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system_file), "--output", str(out)]
    first = subprocess.Popen([*cli, "--stop-time", "30"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out.exists() and out.stat().st_size > 5000):
        time.sleep(0.05)
    second = subprocess.run([*cli, "--stop-time", "0.1"], capture_output=True, text=True, timeout=300)
    first.send_signal(signal.SIGINT)
    first.communicate(timeout=60)
    assert second.returncode == 2, second.stderr
    assert "another run is writing this result file" in second.stderr and len(second.stderr.splitlines()) == 1
    data = out.read_bytes()
    assert data.endswith(b"\n") and data.count(b"\n") > 10
    assert len({line.count(b",") for line in data.split(b"\n")[:-1]}) == 1  # one run's rows only
