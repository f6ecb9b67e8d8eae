"""Running the ``fmpy`` and ``tora-cosim`` programs of this environment as a user would,
and comparing result CSVs column by column."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

BIN = Path(sys.executable).parent


def start_program(command: str | list[str], cwd: Path) -> subprocess.Popen:
    """Start ``fmpy ...`` or ``tora-cosim ...`` (the programs next to this Python) in cwd."""
    words = shlex.split(command) if isinstance(command, str) else list(command)
    if (BIN / words[0]).exists():
        words[0] = str(BIN / words[0])
    return subprocess.Popen(words, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish_program(process: subprocess.Popen, timeout: float = 300) -> subprocess.CompletedProcess:
    """Wait for a started program; a non-zero exit fails with its stderr."""
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0, f"{process.args!r} exited with {process.returncode}:\n{stderr[-3000:]}"
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def run_program(command: str | list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run a program to its end in cwd (see :func:`start_program`)."""
    return finish_program(start_program(command, cwd), timeout)


def read_result(path: Path) -> pd.DataFrame:
    """A result CSV with Booleans (fmpy writes True/False, we write 1/0) as floats."""
    frame = pd.read_csv(path)
    return frame.astype(float)


def column_differences(result: pd.DataFrame, reference: pd.DataFrame) -> dict[str, float]:
    """Max |difference| of every column the two share, rows matched one to one
    (which needs the same time column, exactly)."""
    assert len(result) == len(reference), (len(result), len(reference))
    assert np.array_equal(result["time"].to_numpy(), reference["time"].to_numpy())
    shared = [c for c in reference.columns if c in result.columns and c != "time"]
    return {c: float(np.max(np.abs(result[c].to_numpy() - reference[c].to_numpy()))) for c in shared}
