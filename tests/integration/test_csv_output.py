"""The result file against the values the master held: every row, every bit."""

import numpy as np
import pandas as pd
import pytest

from orchestrator.api import simulate


@pytest.mark.parametrize("output_interval", [None, 0.007])
def test_the_csv_holds_every_row_exactly_as_recorded(system_file, tmp_path, output_interval):
    """Reals are written round-trip exact (repr), so reading the CSV back gives the
    recorder's values to the bit, and the last row (the stop time) is there too,
    decimated or not."""
    out = tmp_path / "result.csv"
    options = {} if output_interval is None else {"output_interval": output_interval}
    recorded = simulate(system_file, stop_time=0.5, output=out, **options)
    written = pd.read_csv(out)
    assert list(written.columns) == list(recorded.columns)
    assert len(written) == len(recorded) and written["time"].iloc[-1] == pytest.approx(0.5, abs=1e-12)
    a, b = recorded.to_numpy(np.float64), written.to_numpy(np.float64)
    assert np.array_equal(a.view(np.int64), b.view(np.int64))
    assert len(out.read_bytes().split(b"\n")) == len(recorded) + 2  # header, rows, the final newline
