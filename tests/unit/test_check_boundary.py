"""``check``'s strict test at exactly its tolerance, as pure functions (the unit tier).

|result - reference| <= atol + rtol max|reference|: an error equal to the tolerance
passes, the next float above it fails.  The values are dyadic so that every
difference and tolerance below is exact in binary floating point.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from orchestrator.check import CheckReport, SignalCheck, check_result
from orchestrator.protocol import MasterError

TIMES = np.arange(9) * 0.125
# 0 .. -16: max|reference| is not max(reference); the cross-check band (1.6) is far wider than the errors
REFERENCE = -16.0 * TIMES
ERROR = 0.5


def _write(path: Path, column: str, values) -> Path:
    rows = "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(TIMES, values))
    path.write_text(f'"time","{column}"\n{rows}')
    return path


@pytest.fixture
def files(tmp_path) -> tuple[Path, Path]:
    reference = _write(tmp_path / "reference.csv", "plant.q1", REFERENCE)
    result = _write(tmp_path / "result.csv", "plant.q1", REFERENCE + ERROR)  # off by exactly 0.5 everywhere
    return result, reference


def below(x: float) -> float:
    return math.nextafter(x, -math.inf)


def test_a_signal_at_exactly_its_tolerance_passes_and_one_ulp_above_fails():
    assert SignalCheck("x", max_error=1e-6, at_time=0.0, tolerance=1e-6, band_outliers=0.0).passed
    assert not SignalCheck("x", max_error=math.nextafter(1e-6, 1.0), at_time=0.0, tolerance=1e-6,
                           band_outliers=0.0).passed
    assert SignalCheck("x", max_error=0.0, at_time=0.0, tolerance=0.0, band_outliers=0.0).passed  # atol 0: exact
    assert not SignalCheck("x", max_error=5e-324, at_time=0.0, tolerance=0.0, band_outliers=0.0).passed
    # Inside the strict tolerance but outside the cross-check band: fails all the same.
    assert not SignalCheck("x", max_error=0.0, at_time=0.0, tolerance=1.0, band_outliers=0.01).passed


def test_a_report_passes_only_if_every_signal_does_and_nothing_is_missing():
    good = SignalCheck("a", 1.0, 0.0, 1.0, 0.0)
    bad = SignalCheck("b", math.nextafter(1.0, 2.0), 0.0, 1.0, 0.0)
    assert CheckReport(Path("r.csv"), [good]).passed
    assert not CheckReport(Path("r.csv"), [good, bad]).passed
    assert not CheckReport(Path("r.csv"), [good], problems=["result has no column 'plant.q2'"]).passed
    assert CheckReport(Path("r.csv"), [good, bad]).worst is bad
    assert "FAIL" in CheckReport(Path("r.csv"), [good, bad]).describe().splitlines()[0]


@pytest.mark.parametrize(
    "atol, rtol",
    [
        (ERROR, 0.0),  # atol alone
        (0.0, ERROR / 16.0),  # rtol alone: rtol max|reference| = 0.5
        (0.25, 0.25 / 16.0),  # both: 0.25 + 0.25
    ],
    ids=["atol", "rtol", "atol+rtol"],
)
def test_check_result_at_exactly_the_tolerance_passes_and_just_below_it_fails(files, atol, rtol):
    result, reference = files
    at = check_result(result, reference, atol=atol, rtol=rtol)
    (signal,) = at.signals
    assert (signal.name, signal.max_error, signal.tolerance, signal.band_outliers) == ("plant.q1", ERROR, ERROR, 0.0)
    assert at.passed, at.describe()
    for _ in range(4):  # the tolerance just below the error: a few ulps off atol (or rtol)
        atol, rtol = (below(atol), rtol) if atol else (atol, below(rtol))
        if atol + rtol * 16.0 < ERROR:
            break
    assert atol + rtol * 16.0 < ERROR
    past = check_result(result, reference, atol=atol, rtol=rtol)
    assert past.signals[0].max_error == ERROR and past.signals[0].tolerance < ERROR
    assert not past.passed, past.describe()


def test_rtol_scales_with_the_largest_reference_value_not_the_local_one(files):
    """The error at t = 0 (reference 0) is as large as at the end (reference -16)."""
    result, reference = files
    report = check_result(result, reference, atol=0.0, rtol=ERROR / 16.0)
    assert report.passed and report.signals[0].tolerance == ERROR


@pytest.mark.parametrize("atol, rtol", [(-1e-9, 0.0), (0.0, -1e-9), (math.nan, 0.0), (0.0, math.inf)])
def test_a_tolerance_that_is_not_a_finite_number_at_least_0_is_refused(files, atol, rtol):
    result, reference = files
    with pytest.raises(MasterError, match="a tolerance must be a finite number >= 0"):
        check_result(result, reference, atol=atol, rtol=rtol)
