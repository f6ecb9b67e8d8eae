"""Compare a run with reference results, two ways, and say which signal is worst.

1. fmpy's cross-check band (the tube of ``fmpy.util.validate_result``, 10 % of the
   reference's range around it, widened over neighbouring samples); any sample
   outside it fails.  ``validate_result`` resamples the reference to 1000 points,
   which cuts the few-millisecond torque spikes at slot starts out of their own
   band, so its ``validate_signal`` is called here at the reference's resolution;
2. a strict element-wise test on the reference's time grid:
   |result - reference| <= atol + rtol * max|reference| per signal.

References are CSV files in the FMI cross-check layout.  Their columns are either
full result names (``plant.q1``) or an FMU's own variable names (``q1``), which are
looked up under ``instance`` (which reference belongs to which instance is the
caller's knowledge; see :mod:`orchestrator.tora.references`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .protocol import MasterError

__all__ = ["CheckReport", "SignalCheck", "check_all", "check_result", "inside", "read_cross_check_csv", "rows_at"]


@dataclass
class SignalCheck:
    name: str
    max_error: float
    at_time: float
    tolerance: float
    band_outliers: float

    @property
    def passed(self) -> bool:
        return self.max_error <= self.tolerance and self.band_outliers == 0.0


@dataclass
class CheckReport:
    reference: Path
    signals: list[SignalCheck] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # e.g. compared on the overlap only

    @property
    def passed(self) -> bool:
        return not self.problems and all(s.passed for s in self.signals)

    @property
    def worst(self) -> SignalCheck | None:
        """The signal that uses most of its strict tolerance."""
        if not self.signals:
            return None
        return max(self.signals, key=lambda s: (not s.passed, s.max_error / s.tolerance if s.tolerance else np.inf))

    def describe(self) -> str:
        lines = [f"reference {self.reference}: {'PASS' if self.passed else 'FAIL'}"]
        lines += [f"  {problem}" for problem in self.problems]
        lines += [f"  note: {note}" for note in self.notes]
        for s in sorted(self.signals, key=lambda s: s.name):
            verdict = "ok " if s.passed else "BAD"
            lines.append(
                f"  {verdict} {s.name:<24} max |error| {s.max_error:.3e} at t = {s.at_time:.3f} s "
                f"(tolerance {s.tolerance:.1e}); outside the cross-check band: {100 * s.band_outliers:.2f} %"
            )
        worst = self.worst
        if worst is not None:
            lines.append(f"  worst signal: {worst.name} (max |error| {worst.max_error:.3e} at t = {worst.at_time:.3f} s)")
        return "\n".join(lines)


def read_cross_check_csv(path: Path) -> np.ndarray:
    """A CSV with a quoted header and numeric rows, as a structured array (time first).

    Refused with a one-line MasterError (so ``check`` exits 2, not 1): a file that is
    not a regular file (a FIFO would block), whose last line is incomplete, a row
    with a field too few or too many, a non-numeric value, and times that do not
    increase from row to row (duplicated rows)."""
    import io

    import pandas as pd

    from .csvfile import read_complete_lines

    path = Path(path)
    data = read_complete_lines(path)
    try:
        frame = pd.read_csv(io.BytesIO(data))
    except Exception as error:
        raise MasterError(f"{path}: not a readable CSV ({str(error).splitlines()[0]})") from None
    if frame.empty or frame.columns[0] != "time":
        raise MasterError(f"{path}: not a result file (the first column must be 'time')")
    separators = len(frame.columns) - 1
    for number, line in enumerate(data.split(b"\n")[1:-1], start=2):
        if line.count(b",") != separators:
            raise MasterError(f"{path}: line {number} has {line.count(b',') + 1} fields, the header {separators + 1}")
    try:
        values = frame.to_numpy(dtype=float)
    except ValueError:
        raise MasterError(f"{path}: has non-numeric values") from None
    steps = np.diff(values[:, 0])
    if not np.all(steps > 0):
        bad = int(np.argmin(steps > 0))
        raise MasterError(f"{path}: the time does not increase from line {bad + 2} to line {bad + 3} "
                          f"({values[bad, 0]!r} -> {values[bad + 1, 0]!r}: duplicated or out-of-order rows)")
    dtype = np.dtype([(str(name), np.float64) for name in frame.columns])
    return np.rec.fromarrays(values.T, dtype=dtype)


def _tolerance(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise MasterError(f"--{name} {value!r}: a tolerance must be a finite number >= 0")
    return float(value)


def inside(t_ref: np.ndarray, t_res: np.ndarray) -> np.ndarray:
    """Which reference times lie within the result's time range (1e-9 s either side)."""
    return (t_ref >= t_res[0] - 1e-9) & (t_ref <= t_res[-1] + 1e-9)


def rows_at(t_ref: np.ndarray, t_res: np.ndarray) -> np.ndarray | None:
    """The reference rows at the times of a result with fewer rows than the reference
    (one written with an output interval: every k-th communication point), or None
    when the result has as many rows or some of its times are not reference times."""
    if len(t_res) >= len(t_ref):
        return None
    index = np.clip(np.searchsorted(t_ref, t_res), 1, len(t_ref) - 1)
    nearest = np.where(np.abs(t_ref[index - 1] - t_res) <= np.abs(t_ref[index] - t_res), index - 1, index)
    if len(nearest) < 2 or np.any(np.abs(t_ref[nearest] - t_res) > 1e-9):
        return None
    return nearest


def check_result(
    result_path: Path,
    reference_path: Path,
    instance: str | None = None,
    atol: float = 1e-6,
    rtol: float = 0.0,
    overlap: bool = False,
) -> CheckReport:
    """Check one result file against one reference file.

    A result that covers less time than the reference is refused (MasterError),
    unless ``overlap``: then only the reference's samples inside the result's time
    range are compared (a short smoke run against long references)."""
    from fmpy.util import validate_signal

    atol, rtol = _tolerance("atol", atol), _tolerance("rtol", rtol)
    result = read_cross_check_csv(result_path)
    reference = read_cross_check_csv(reference_path)
    report = CheckReport(Path(reference_path))
    t_res, t_ref = result["time"], reference["time"]
    covered = f"{result_path} covers {t_res[0]:g}..{t_res[-1]:g} s, the reference {t_ref[0]:g}..{t_ref[-1]:g} s"
    if t_res[-1] < t_ref[-1] - 1e-9 or t_res[0] > t_ref[0] + 1e-9:
        common = inside(t_ref, t_res)
        if not overlap:
            raise MasterError(f"{covered}; check the overlapping part with --overlap")
        if np.count_nonzero(common) < 2:
            raise MasterError(f"{covered}: they do not overlap")
        reference = reference[common]
        t_ref = reference["time"]
        report.notes.append(f"compared on the overlap {t_ref[0]:g}..{t_ref[-1]:g} s only")
    shared = rows_at(t_ref, t_res)
    if shared is not None:  # interpolating between its rows would compare what it never held
        reference = reference[shared]
        t_ref = reference["time"]
        report.notes.append(f"compared at the result's {len(t_ref)} rows, a subset of the reference's")
    for name in reference.dtype.names[1:]:
        column = name if instance is None or "." in name else f"{instance}.{name}"
        if column not in result.dtype.names:
            report.problems.append(f"result has no column {column!r}")
            continue
        y_ref = reference[name]
        y = np.interp(t_ref, t_res, result[column])
        errors = np.abs(y - y_ref)
        worst = int(np.argmax(errors))
        tolerance = atol + rtol * float(np.max(np.abs(y_ref)))
        *_, outside = validate_signal(
            t=t_res.copy(), y=result[column].copy(), t_ref=t_ref.copy(), y_ref=y_ref.copy(), num=min(len(t_ref), 100_000)
        )
        report.signals.append(
            SignalCheck(column, float(errors[worst]), float(t_ref[worst]), tolerance, float(np.mean(outside)))
        )
    return report


def check_all(
    result_path: Path, references: Sequence[tuple[Path, str | None]], atol: float, rtol: float,
    overlap: bool = False,
) -> list[CheckReport]:
    return [check_result(result_path, path, instance, atol, rtol, overlap) for path, instance in references]
