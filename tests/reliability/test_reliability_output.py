"""Outputs that cannot be corrupted: whole lines under SIGKILL, one writer per file,
disk full as one line, no leaked descriptor."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrator.csvfile import PAGE_SIZE, CsvWriter, LockedFile, csv_header, read_complete_lines
from orchestrator.protocol import MasterError, OutputFailed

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


def _assert_whole_rows(data: bytes, columns: int, parse: bool = True) -> int:
    """Every line a complete row of ``columns`` numbers (``parse``: each field read as a
    number, else only the last line's); returns the number of rows."""
    assert data.endswith(b"\n"), f"the file ends inside a row: {data[-80:]!r}"
    lines = data.split(b"\n")[:-1]
    assert lines[0].count(b",") == columns - 1
    assert {line.count(b",") for line in lines} == {columns - 1}
    for line in lines[1:] if parse else lines[1:][-1:]:
        [float(field) for field in line.split(b",")]
    return len(lines) - 1


def _kill_writers(folder: Path, count: int, batch: int, wanted: int, script: str = KILLER) -> tuple[int, int, int]:
    """Kill writers until ``wanted`` kills landed inside a write (at most ``count``):
    (writers killed, kills inside a write, files that end inside a row)."""
    completed = subprocess.run([sys.executable, "-c", script, str(folder), str(batch), str(count), "12", str(wanted)],
                               capture_output=True, text=True, timeout=120)
    word, attempts, inside = completed.stdout.split()
    assert word == "done", completed.stderr
    torn = sum(not path.read_bytes().endswith(b"\n") for path in folder.glob("killed_*.csv"))
    return int(attempts), int(inside), torn


def test_sigkill_at_random_moments_never_leaves_a_torn_line(tmp_path):
    """Writers killed at random moments until 15 kills landed inside a multi-megabyte
    write: no torn line.  The control, the same kills without the page placement (one
    page as large as the file), tears lines: the kernel really stops a write at a page."""
    (tmp_path / "placed").mkdir()
    attempts, inside, torn = _kill_writers(tmp_path / "placed", 300, 5_000, 15)
    assert torn == 0
    assert inside == 15, (attempts, inside)  # the test really exercised kills inside a write
    for path in (tmp_path / "placed").glob("killed_*.csv"):
        _assert_whole_rows(path.read_bytes(), 14, parse=False)
    (tmp_path / "control").mkdir()
    unplaced = KILLER.replace("flush_seconds=1e9)", "flush_seconds=1e9, page_size=1 << 62)")
    assert unplaced != KILLER
    _, inside, torn = _kill_writers(tmp_path / "control", 300, 5_000, 5, unplaced)
    assert inside == 5 and torn > 0


def test_no_line_crosses_a_page_boundary(tmp_path):
    """The placement itself: every page boundary of the file is a line end."""
    out = tmp_path / "placed.csv"
    writer = CsvWriter(out, batch_rows=777)
    rng = np.random.default_rng(3)
    columns = [f"a.v{i}" for i in range(7)] + ["a.k"]
    values = np.zeros(8)
    writer.started(columns, ["Real"] * 7 + ["Integer"], 0.0, values, 20_000)
    for step in range(1, 20_001):
        values[:7] = rng.standard_normal(7) * 10.0 ** rng.integers(-20, 20, 7)
        values[7] = step
        writer.stepped(step, step * 1e-3, values)
    writer.finished(None)
    data = out.read_bytes()
    assert len(data) > 50 * PAGE_SIZE
    for boundary in range(PAGE_SIZE, len(data), PAGE_SIZE):
        assert data[boundary - 1:boundary] == b"\n", boundary
    assert _assert_whole_rows(data, 9) == 20_001
    frame = __import__("pandas").read_csv(out)
    assert frame["a.k"].dtype == np.int64 and frame["a.k"].iloc[-1] == 20_000  # padding reads as the number


def test_a_second_writer_is_refused_and_the_first_file_stays_intact(tmp_path):
    out = tmp_path / "shared.csv"
    first = CsvWriter(out)
    first.started(["a.x"], ["Real"], 0.0, np.zeros(1), 10)
    for step in range(1, 6):
        first.stepped(step, step * 0.1, np.full(1, step))
    first.flush()
    before = out.read_bytes()
    second = CsvWriter(out)
    with pytest.raises(MasterError, match="another run is writing this result file"):
        second.started(["b.y"], ["Real"], 0.0, np.zeros(1), 10)
    assert out.read_bytes() == before  # not truncated by the refused writer
    first.finished(None)
    assert _assert_whole_rows(out.read_bytes(), 2) == 6


@pytest.mark.parametrize("case", ["directory", "under a file", "empty name", "too long", "read-only folder"])
def test_an_unwritable_output_is_one_line(tmp_path, case):
    (tmp_path / "plain").write_text("x")
    readonly = tmp_path / "ro"
    readonly.mkdir()
    readonly.chmod(0o500)
    path = {"directory": tmp_path, "under a file": tmp_path / "plain" / "r.csv", "empty name": "",
            "too long": tmp_path / ("x" * 300), "read-only folder": readonly / "r.csv"}[case]
    if case == "read-only folder" and os.geteuid() == 0:
        path = Path("/proc/no-such-file.csv")  # root may write anywhere else; not into /proc
    with pytest.raises(MasterError, match="cannot write the result file|needs a name") as caught:
        LockedFile(path)
    assert "\n" not in str(caught.value)


def test_a_quote_in_an_instance_name_is_escaped_and_a_line_break_refused():
    assert csv_header(["time", 'my "plant".x']) == '"time","my ""plant"".x"\n'
    with pytest.raises(MasterError, match="line break"):
        csv_header(["time", "bad\nname.x"])


def test_a_torn_last_line_is_detected_by_the_reader(tmp_path):
    torn = tmp_path / "torn.csv"
    torn.write_bytes(b'"time","a.x"\n0.0,1.0\n0.1,2.')
    with pytest.raises(MasterError, match="line 3 is incomplete"):
        read_complete_lines(torn)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(MasterError, match="not a regular file"):
        read_complete_lines(fifo)  # and does not hang


def _open_descriptors() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_dev_full_fails_with_one_line_and_leaks_no_descriptor():
    before = _open_descriptors()
    for _ in range(50):
        writer = CsvWriter(Path("/dev/full"), batch_rows=10)
        writer.started(["a.x"], ["Real"], 0.0, np.zeros(1), 100)
        with pytest.raises(OutputFailed, match="/dev/full: No space left on device"):
            for step in range(1, 101):
                writer.stepped(step, step * 0.1, np.zeros(1))
            writer.finished(None)
        writer.finished(OutputFailed("already reported"))  # the master's finally: no second error
    assert _open_descriptors() == before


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
            assert len(data) > 30_000 and _assert_whole_rows(data, 3) == writer.rows_written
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
    second = subprocess.run([*cli, "--stop-time", "0.1"], capture_output=True, text=True, timeout=120)
    first.send_signal(signal.SIGINT)
    first.communicate(timeout=60)
    assert second.returncode == 2, second.stderr
    assert "another run is writing this result file" in second.stderr and len(second.stderr.splitlines()) == 1
    data = out.read_bytes()
    assert data.endswith(b"\n") and data.count(b"\n") > 10
    assert len({line.count(b",") for line in data.split(b"\n")[:-1]}) == 1  # one run's rows only
