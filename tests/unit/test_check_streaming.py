"""``check`` streams its result (memory stays small for a file of any size:
tests/reliability/test_check_large_files.py), a file that is no result is named for
what it is (compressed, binary, no rows, empty), streaming in small blocks gives the
report that whole files give, and the strict tolerance atol + rtol * max|reference|
holds at exactly its value and fails just past it."""

from __future__ import annotations

import bz2
import gzip
import lzma
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator import csvreader
from orchestrator.check import _band, _outside, check_result
from tests.check_inputs import CLOSED_LOOP_REFERENCE, SET_OPTIONS, check_cli

# -- memory ---------------------------------------------------------------------------------------


# -- what a file that is no result is ----------------------------------------------------------------

def _zipped(data: bytes) -> bytes:
    import io

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("result.csv", data)
    return buffer.getvalue()


@pytest.mark.parametrize("kind, pack, message", [
    ("gzip", gzip.compress, "a gzip-compressed file, not a CSV (decompress it first)"),
    ("bzip2", bz2.compress, "a bzip2-compressed file, not a CSV"),
    ("xz", lzma.compress, "an xz-compressed file, not a CSV"),
    ("zip", _zipped, "a zip archive, not a CSV"),
    ("nul", lambda data: data[:5000] + b"\x00" + data[5000:], "a binary file, not a CSV (a NUL byte on line "),
    ("latin-1", lambda data: data[:5000] + "é".encode("latin-1") + data[5000:],
     "a binary file, not a CSV (line "),
    ("header only", lambda data: data.partition(b"\n")[0] + b"\n", "a header without rows"),
    ("header without end", lambda data: data.partition(b"\n")[0], "no complete line (no row; the header"),
    ("empty", lambda data: b"", "the file is empty (no header, no rows)"),
    ("no time", lambda data: b'"t","x"\n0.0,1.0\n', "not a result file (the first column must be 'time', it is 't')"),
    ("twice", lambda data: b'"time","x","x"\n0.0,1.0,2.0\n', "the header names column 'x' twice"),
    ("empty line", lambda data: data.replace(b"\n", b"\n\n", 3), "line 2 is empty"),
    ("word", lambda data: data.replace(b"\n0.003,", b"\n0.003,abc"), "has non-numeric values (line 5: 'abc"),
])
def test_a_file_that_is_no_result_is_named_in_one_line(tmp_path, capsys, kind, pack, message):
    bad = tmp_path / f"{kind}.csv"
    head = b"".join(CLOSED_LOOP_REFERENCE.read_bytes().splitlines(keepends=True)[:200])  # small: quick to pack
    bad.write_bytes(pack(head))
    for arguments in ([str(bad), *SET_OPTIONS], [str(CLOSED_LOOP_REFERENCE), "--reference", str(bad)]):
        code, _, err = check_cli(["check", *arguments], capsys)
        assert code == 2 and f"{bad}: {message}" in err and len(err.splitlines()) == 1, err


def test_the_line_numbers_of_a_binary_file_are_its_own(tmp_path, capsys):
    data = CLOSED_LOOP_REFERENCE.read_bytes()
    lines = data.split(b"\n")
    bad = tmp_path / "nul.csv"
    bad.write_bytes(b"\n".join(lines[:3000]) + b"\n\x00" + b"\n".join(lines[3000:]))
    assert check_cli(["check", str(bad), *SET_OPTIONS], capsys)[2].endswith("(a NUL byte on line 3001)")


def test_a_line_without_end_is_refused_after_at_most_max_line_bytes(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(csvreader, "MAX_LINE_BYTES", 100_000)
    endless = tmp_path / "endless.csv"
    endless.write_bytes(b"1" * 5_000_000)
    code, _, err = check_cli(["check", str(endless)], capsys)
    assert code == 2 and "line 1 is longer than" in err


def test_a_large_file_is_no_reference(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(csvreader, "MAX_WHOLE_BYTES", 100_000)
    code, _, err = check_cli(["check", str(CLOSED_LOOP_REFERENCE), "--reference", str(CLOSED_LOOP_REFERENCE)], capsys)
    assert code == 2 and "a reference is read whole" in err and "give the larger file as the result" in err


# -- streaming changes nothing ----------------------------------------------------------------------

def _write(path: Path, names: list[str], columns: list[np.ndarray]) -> Path:
    lines = ['"' + '","'.join(names) + '"'] + [",".join(repr(float(v)) for v in row) for row in zip(*columns)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_small_blocks_give_the_report_of_whole_files(tmp_path, monkeypatch):
    """Reference times between two blocks, at a block's last row, before the result's
    first and after its last row: 4 kB blocks give what 1 MB blocks (here: the whole
    file) give, for a result sampled more finely and on other times than the reference."""
    rng = np.random.default_rng(3)
    t_res = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 20_000)) - 1e-3
    t_ref = np.linspace(0.0, t_res[-1] + 5e-10, 3001)
    result = _write(tmp_path / "result.csv", ["time", "a.x", "a.y"],
                    [t_res, np.sin(t_res), np.cos(3 * t_res) + rng.normal(0, 1e-3, t_res.size)])
    reference = _write(tmp_path / "reference.csv", ["time", "x", "y"], [t_ref, np.sin(t_ref), np.cos(3 * t_ref)])
    whole = check_result(result, reference, "a", 1e-4, 1e-3).describe()
    monkeypatch.setattr(csvreader, "BLOCK_BYTES", 4096)
    assert check_result(result, reference, "a", 1e-4, 1e-3).describe() == whole
    assert "BAD a.y" in whole and "ok  a.x" in whole


@pytest.mark.parametrize("seed", range(5))
def test_the_band_is_fmpys(seed):
    from fmpy.util import validate_signal

    rng = np.random.default_rng(seed)
    t_ref = np.sort(rng.uniform(0, 10, 400))
    y_ref = np.cumsum(rng.normal(0, 1, t_ref.size))
    t = np.sort(rng.uniform(-1, 11, 3000))
    y = np.interp(t, t_ref, y_ref) + rng.normal(0, 0.1 * np.ptp(y_ref), t.size)
    expected = validate_signal(t=t.copy(), y=y.copy(), t_ref=t_ref.copy(), y_ref=y_ref.copy(), num=t_ref.size)
    band = _band(t_ref, y_ref, t_ref.size)
    for ours, theirs in zip(band, expected[:3]):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)
    outside = _outside(band, t, y)
    assert outside.any() and np.array_equal(outside, expected[3])


# -- the strict tolerance at its boundary (issue 25, item 3) -----------------------------------------

ATOL, RTOL = 2.0**-10, 2.0**-8  # binary fractions: atol + rtol * 4 is exact, and so is every error below


@pytest.fixture
def reference_at_4(tmp_path) -> Path:
    """A reference whose largest |value| is 4 (tolerance ATOL + RTOL * 4 = 2**-10 + 2**-6)."""
    t = np.arange(0, 101) * 0.01
    y = 4.0 * np.sin(np.pi * t)
    assert np.max(np.abs(y)) == 4.0
    return _write(tmp_path / "reference.csv", ["time", "x"], [t, y])


def _result_off_by(tmp_path: Path, reference: Path, error: float) -> Path:
    data = np.loadtxt(reference, delimiter=",", skiprows=1)
    y = data[:, 1].copy()
    y[37] += error
    return _write(tmp_path / f"result_{error!r}.csv", ["time", "a.x"], [data[:, 0], y])


@pytest.mark.parametrize("error, passes", [
    (ATOL + RTOL * 4.0, True),                      # exactly at the tolerance
    (ATOL + RTOL * 4.0 + 2.0**-40, False),          # just past it
    (ATOL, True),
    (-(ATOL + RTOL * 4.0), True),
    (-(ATOL + RTOL * 4.0) - 2.0**-40, False),
])
def test_the_tolerance_is_atol_plus_rtol_times_the_largest_reference_value(tmp_path, capsys, reference_at_4, error,
                                                                            passes):
    y_37 = float(np.loadtxt(reference_at_4, delimiter=",", skiprows=1)[37, 1])
    assert (y_37 + error) - y_37 == error  # the error is exactly what the files hold
    result = _result_off_by(tmp_path, reference_at_4, error)
    arguments = ["check", str(result), "--reference", str(reference_at_4), "--instance", "a",
                 "--atol", repr(ATOL), "--rtol", repr(RTOL)]
    code, out, err = check_cli(arguments, capsys)
    assert code == (0 if passes else 1), out + err
    assert f"max |error| {abs(error):.3e} at t = 0.370 s (tolerance {ATOL + RTOL * 4:.1e})" in out


def test_both_tolerances_count(tmp_path, capsys, reference_at_4):
    """The file at exactly atol + rtol * 4 fails with either tolerance alone."""
    result = _result_off_by(tmp_path, reference_at_4, ATOL + RTOL * 4.0)
    base = ["check", str(result), "--reference", str(reference_at_4), "--instance", "a"]
    assert check_cli([*base, "--atol", repr(ATOL), "--rtol", repr(RTOL)], capsys)[0] == 0
    assert check_cli([*base, "--atol", repr(ATOL), "--rtol", "0"], capsys)[0] == 1
    assert check_cli([*base, "--atol", "0", "--rtol", repr(RTOL)], capsys)[0] == 1
