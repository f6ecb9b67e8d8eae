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


def run_program(command: str | list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``fmpy ...`` or ``tora-cosim ...`` (the programs next to this Python) in cwd;
    a non-zero exit fails with the program's stderr."""
    words = shlex.split(command) if isinstance(command, str) else list(command)
    if (BIN / words[0]).exists():
        words[0] = str(BIN / words[0])
    completed = subprocess.run(words, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert completed.returncode == 0, f"{command!r} exited with {completed.returncode}:\n{completed.stderr[-3000:]}"
    return completed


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
