"""tora-cosim check on files far larger than memory should allow: a 90 MB result and a sparse
2 GB file, checked in little memory."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.check_inputs import CLOSED_LOOP_REFERENCE, SET_OPTIONS, check_cli
from tests.paths import ROOT

# VmHWM is the peak of the child's own memory map (getrusage's ru_maxrss would also
# count the parent's peak, which Linux carries over fork and exec).
PROBE = ("import sys\nfrom orchestrator.tora.cli import main\ncode = main(sys.argv[1:])\n"
         "peak = next(int(line.split()[1]) for line in open('/proc/self/status') if line.startswith('VmHWM:'))\n"
         "print(peak // 1024, code)")


def _check_in_child(arguments: list[str]) -> tuple[int, int, str, str]:
    """(peak RSS in MB, exit code, stdout, stderr) of ``tora-cosim check`` in a child."""
    completed = subprocess.run([sys.executable, "-c", PROBE, "check", *arguments], capture_output=True, text=True,
                               timeout=600, cwd=ROOT)
    *report, last = completed.stdout.strip().splitlines()
    peak_mb, code = map(int, last.split())
    return peak_mb, code, "\n".join(report), completed.stderr.strip()


def test_a_sparse_2_gb_file_is_named_binary_in_little_memory(tmp_path):
    sparse = tmp_path / "sparse.csv"
    with open(sparse, "wb") as handle:
        handle.truncate(2 * 1024**3)
    peak_mb, code, _, err = _check_in_child([str(sparse)])
    assert code == 2 and f"{sparse}: a binary file, not a CSV" in err and len(err.splitlines()) == 1, err
    assert peak_mb < 100, peak_mb


def _large_result(path: Path, size: int = 90_000_000) -> Path:
    """A closed-loop result of about ``size`` bytes: the committed 5 s set, then the same
    rows again and again at later times (one row per ms, as a 15 min run writes)."""
    data = CLOSED_LOOP_REFERENCE.read_bytes()
    header, _, body = data.partition(b"\n")
    rows = [line.split(b",", 1)[1] for line in body.split(b"\n")[1:-1]]  # without the row at t = 0
    step = 0.001
    with open(path, "wb") as out:
        out.write(data)
        index = len(rows)
        while out.tell() < size:
            block = []
            for row in rows:
                index += 1
                block.append(repr(round(index * step, 9)).encode() + b"," + row)
            out.write(b"\n".join(block) + b"\n")
    return path


def test_a_90_mb_result_is_checked_in_little_memory_and_passes(tmp_path, capsys):
    big = _large_result(tmp_path / "big.csv")
    assert big.stat().st_size > 90_000_000
    peak_mb, code, report, err = _check_in_child([str(big), *SET_OPTIONS])
    assert code == 0 and report.endswith("check passed"), report + err
    assert peak_mb < 100, peak_mb
    # the same report as the set's own 5 s, but for the share outside the band (more rows)
    own = check_cli(["check", str(CLOSED_LOOP_REFERENCE), *SET_OPTIONS], capsys)[1]
    strict = [line.split(";")[0] for line in report.splitlines()]
    assert strict == [line.split(";")[0] for line in own.strip().splitlines()]
