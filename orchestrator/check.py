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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .protocol import MasterError

__all__ = ["CheckReport", "SignalCheck", "check_all", "check_result", "read_cross_check_csv"]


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
    """A CSV with a quoted header and numeric rows, as a structured array (time first)."""
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise MasterError(f"{path}: no such file")
    try:
        frame = pd.read_csv(path)
    except Exception as error:
        raise MasterError(f"{path}: not a readable CSV ({str(error).splitlines()[0]})") from None
    if frame.empty or frame.columns[0] != "time":
        raise MasterError(f"{path}: not a result file (the first column must be 'time')")
    try:
        values = frame.to_numpy(dtype=float)
    except ValueError:
        raise MasterError(f"{path}: has non-numeric values") from None
    dtype = np.dtype([(str(name), np.float64) for name in frame.columns])
    return np.rec.fromarrays(values.T, dtype=dtype)


def check_result(
    result_path: Path,
    reference_path: Path,
    instance: str | None = None,
    atol: float = 1e-6,
    rtol: float = 0.0,
) -> CheckReport:
    """Check one result file against one reference file."""
    from fmpy.util import validate_signal

    result = read_cross_check_csv(result_path)
    reference = read_cross_check_csv(reference_path)
    report = CheckReport(Path(reference_path))
    t_res, t_ref = result["time"], reference["time"]
    if t_res[-1] < t_ref[-1] - 1e-9 or t_res[0] > t_ref[0] + 1e-9:
        report.problems.append(
            f"result covers {t_res[0]:g}..{t_res[-1]:g} s, the reference {t_ref[0]:g}..{t_ref[-1]:g} s"
        )
        return report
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
    result_path: Path, references: Sequence[tuple[Path, str | None]], atol: float, rtol: float
) -> list[CheckReport]:
    return [check_result(result_path, path, instance, atol, rtol) for path, instance in references]
