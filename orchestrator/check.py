"""Compare a run with reference results, two ways, and say which signal is worst.

1. fmpy's cross-check band (the tube of ``fmpy.util.validate_result``, 10 % of the
   reference's range around it, widened over neighbouring samples); any sample
   outside it fails.  ``validate_result`` resamples the reference to 1000 points,
   which cuts the few-millisecond torque spikes at slot starts out of their own
   band, so its ``validate_signal`` band is made here at the reference's resolution
   (in numpy: see :func:`_band`);
2. a strict element-wise test on the reference's time grid:
   |result - reference| <= atol + rtol * max|reference| per signal.

References are CSV files in the FMI cross-check layout.  Their columns are either
full result names (``plant.q1``) or an FMU's own variable names (``q1``), which are
looked up under ``instance`` (which reference belongs to which instance is the
caller's knowledge).

A result is never held whole: it is streamed (:mod:`orchestrator.csvreader`) once to
validate it and learn its time span, then once more for all references together, each
reference time compared as soon as the result's rows around it have passed.  Memory is
the references' and a block's, whatever the size of the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .csvreader import ResultInfo, columns_of, read_whole, scan_result
from .protocol import MasterError

__all__ = ["CheckReport", "SignalCheck", "check_all", "check_result", "inside", "max_errors", "read_cross_check_csv",
           "rows_at", "rows_at_result"]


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
    """A reference-sized CSV (a quoted header and numeric rows) whole, as a structured
    array, time first; refused with a one-line MasterError (so ``check`` exits 2, not 1)
    as :mod:`orchestrator.csvreader` says (not a regular file, compressed, binary, empty,
    no rows, an incomplete last line, a field too few or too many, a non-numeric value,
    times that do not increase, more than MAX_WHOLE_BYTES of values)."""
    return read_whole(Path(path))


def _tolerance(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise MasterError(f"--{name} {value!r}: a tolerance must be a finite number >= 0")
    return float(value)


def inside(t_ref: np.ndarray, first: float, last: float) -> np.ndarray:
    """Which reference times lie within a result's time range first..last (1e-9 s either side)."""
    return (t_ref >= first - 1e-9) & (t_ref <= last + 1e-9)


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


def rows_at_result(reference: np.ndarray, info: ResultInfo) -> np.ndarray | None:
    """:func:`rows_at` for a streamed result: its times are read only when it has fewer
    rows than the reference (and so are no more than the reference holds)."""
    if info.rows >= len(reference):
        return None
    return rows_at(reference["time"], np.concatenate([block[:, 0] for block in columns_of(info.path, ["time"])]))


def _band(t_ref: np.ndarray, y_ref: np.ndarray, num: int, dx: int = 20, dy: float = 0.1):
    """The tube of ``fmpy.util.validate_signal`` (t_band, y_min, y_max) in numpy alone
    (scipy would double ``check``'s memory): the reference resampled to ``num`` points,
    a moving min/max over ``dx`` samples, widened by ``dy`` of its range.  The times of
    a reference increase strictly (the reader refuses others), so fmpy's nudging of
    repeated times has nothing to do; tests/unit/test_check_streaming.py compares the two."""
    from numpy.lib.stride_tricks import sliding_window_view

    t_band = np.linspace(start=t_ref[0], stop=t_ref[-1], num=num)
    y_band = np.interp(t_band, t_ref, y_ref)
    low, high = float(np.min(y_band)), float(np.max(y_band))
    width = (0.5 if low == 0 else abs(low) * dy) if low == high else (high - low) * dy
    windows = sliding_window_view(np.pad(y_band, (dx // 2, dx - 1 - dx // 2), mode="edge"), dx)
    return t_band, windows.min(axis=1) - width, windows.max(axis=1) + width


def _outside(band, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """fmpy's outliers: samples outside the tube, not counting those at or beyond its ends."""
    t_band, y_min, y_max = band
    out = (y < np.interp(t, t_band, y_min)) | (y > np.interp(t, t_band, y_max))
    return out & (t > t_band[0]) & (t < t_band[-1])


class _Comparison:
    """One reference against result columns as the result's rows stream past: the
    result interpolated at each reference time once the rows around it have passed."""

    def __init__(self, reference: np.ndarray, pairs: Sequence[tuple[int, str]], band: bool) -> None:
        self.t_ref = np.ascontiguousarray(reference["time"])
        self.pairs = list(pairs)  # (position among the streamed columns, reference column)
        self.y_ref = [np.ascontiguousarray(reference[name]) for _, name in self.pairs]
        self.next = 0
        self.max_error = [-np.inf] * len(self.pairs)
        self.at_time = [math.nan] * len(self.pairs)
        self.outside = [0] * len(self.pairs)
        num = min(len(self.t_ref), 100_000)
        self.bands = [_band(self.t_ref, y, num) for y in self.y_ref] if band else None

    def feed(self, t: np.ndarray, values: np.ndarray, fresh: int, final: bool = False) -> None:
        """Rows t, values (the first ``fresh`` carried over from the block before)."""
        stop = len(self.t_ref) if final else int(np.searchsorted(self.t_ref, t[-1], side="right"))
        if stop > self.next:
            x = self.t_ref[self.next:stop]
            for j, (position, _) in enumerate(self.pairs):
                errors = np.abs(np.interp(x, t, values[:, position]) - self.y_ref[j][self.next:stop])
                worst = int(np.argmax(errors))  # the first maximum, or the first NaN
                current = self.max_error[j]
                if errors[worst] > current or (math.isnan(errors[worst]) and not math.isnan(current)):
                    self.max_error[j], self.at_time[j] = float(errors[worst]), float(x[worst])
            self.next = stop
        if self.bands is not None and not final:
            for j, (position, _) in enumerate(self.pairs):
                self.outside[j] += int(np.count_nonzero(_outside(self.bands[j], t[fresh:], values[fresh:, position])))


def _stream(info: ResultInfo, columns: Sequence[str], comparisons: Sequence[_Comparison]) -> None:
    """One pass over the result feeding every comparison (the last row of a block is
    carried into the next, so a reference time between two blocks has both rows)."""
    carry = None
    for block in columns_of(info.path, ["time", *columns]):
        rows = block if carry is None else np.concatenate((carry, block))
        for comparison in comparisons:
            comparison.feed(rows[:, 0], rows[:, 1:], 0 if carry is None else 1)
        carry = block[-1:]
    for comparison in comparisons:
        comparison.feed(carry[:, 0], carry[:, 1:], 1, final=True)


def max_errors(info: ResultInfo, jobs: Sequence[tuple[np.ndarray, Sequence[tuple[str, str]]]]) -> list[list[float]]:
    """For each (reference, [(result column, reference column)]): max |result - reference|
    per pair at the reference's times, the result interpolated; all in one pass."""
    columns = sorted({column for _, pairs in jobs for column, _ in pairs})
    comparisons = [_Comparison(reference, [(columns.index(c), name) for c, name in pairs], band=False)
                   for reference, pairs in jobs]
    _stream(info, columns, comparisons)
    return [comparison.max_error for comparison in comparisons]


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
    return check_all(result_path, [(reference_path, instance)], atol, rtol, overlap)[0]


def _planned(info: ResultInfo, reference_path: Path, instance: str | None, overlap: bool):
    """(report, reference rows to compare, [(result column, reference column)])."""
    reference = read_cross_check_csv(reference_path)
    report = CheckReport(Path(reference_path))
    t_ref = reference["time"]
    covered = (f"{info.path} covers {info.first_time:g}..{info.last_time:g} s, the reference "
               f"{t_ref[0]:g}..{t_ref[-1]:g} s")
    if info.last_time < t_ref[-1] - 1e-9 or info.first_time > t_ref[0] + 1e-9:
        common = inside(t_ref, info.first_time, info.last_time)
        if not overlap:
            raise MasterError(f"{covered}; check the overlapping part with --overlap")
        if np.count_nonzero(common) < 2:
            raise MasterError(f"{covered}: they do not overlap")
        reference = reference[common]
        t_ref = reference["time"]
        report.notes.append(f"compared on the overlap {t_ref[0]:g}..{t_ref[-1]:g} s only")
    shared = rows_at_result(reference, info)
    if shared is not None:  # interpolating between its rows would compare what it never held
        reference = reference[shared]
        report.notes.append(f"compared at the result's {len(reference)} rows, a subset of the reference's")
    pairs = []
    for name in reference.dtype.names[1:]:
        column = name if instance is None or "." in name else f"{instance}.{name}"
        if column in info.names:
            pairs.append((column, name))
        else:
            report.problems.append(f"result has no column {column!r}")
    return report, reference, pairs


def check_all(
    result_path: Path, references: Sequence[tuple[Path, str | None]], atol: float, rtol: float,
    overlap: bool = False, info: ResultInfo | None = None,
) -> list[CheckReport]:
    """Every reference against one result, the result streamed once (after the pass of
    :func:`~orchestrator.csvreader.scan_result`, or ``info`` from one already made)."""
    atol, rtol = _tolerance("atol", atol), _tolerance("rtol", rtol)
    info = info or scan_result(Path(result_path))
    plans = [_planned(info, Path(path), instance, overlap) for path, instance in references]
    columns = sorted({column for _, _, pairs in plans for column, _ in pairs})
    comparisons = [_Comparison(reference, [(columns.index(c), name) for c, name in pairs], band=True)
                   for _, reference, pairs in plans]
    _stream(info, columns, comparisons)
    for (report, reference, pairs), comparison in zip(plans, comparisons):
        for j, (column, name) in enumerate(pairs):
            tolerance = atol + rtol * float(np.max(np.abs(reference[name])))
            report.signals.append(SignalCheck(column, comparison.max_error[j], comparison.at_time[j], tolerance,
                                              comparison.outside[j] / info.rows))
    return [report for report, _, _ in plans]
