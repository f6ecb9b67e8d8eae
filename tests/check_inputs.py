"""The committed closed-loop reference set that the check tests read, and the command line
run in this process with its output (tests/unit/test_check_streaming.py,
tests/reliability/test_check_large_files.py)."""

from __future__ import annotations

from orchestrator.tora.cli import main
from tests.paths import ROOT

CLOSED_LOOP_SET = ROOT / "fmus" / "ToraClosedLoop" / "references" / "independent" / "adaptive"
CLOSED_LOOP_REFERENCE = CLOSED_LOOP_SET / "ToraClosedLoop_ref.csv"
SET_OPTIONS = ["--model", "ToraClosedLoop", "--scenario", "independent", "--mode", "adaptive"]


def check_cli(arguments: list[str], capsys) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the command line run in this process."""
    code = main(arguments)
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip()
