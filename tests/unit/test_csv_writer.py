"""The result writer in this process: no line crosses a page boundary, a second writer is
refused, an unwritable output or /dev/full is one line and leaks no descriptor, names are
escaped, and the reader detects a torn last line."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from orchestrator.csvfile import PAGE_SIZE, CsvWriter, LockedFile, csv_header, read_complete_lines
from orchestrator.protocol import MasterError, OutputFailed
from tests.result_files import assert_whole_rows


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
    assert assert_whole_rows(data, 9) == 20_001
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
    assert assert_whole_rows(out.read_bytes(), 2) == 6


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
