"""`tora-cosim run` reports slot-end errors beside the whole-run RMS, accumulated while
the run streams (the observer keeps a few numbers, never the result)."""

import numpy as np
import pandas as pd
import pytest

from orchestrator.api import simulate
from orchestrator.tora.cli import main
from orchestrator.tora.metrics import TrackingObserver


def test_streamed_slot_end_errors_equal_those_of_the_written_csv(system_file, tmp_path):
    tracking = TrackingObserver()
    csv = tmp_path / "r.csv"
    simulate(system_file, stop_time=7.5, output=csv, record=False, observers=[tracking])
    frame = pd.read_csv(csv)
    axis = frame["controller.active_axis"].to_numpy()[1:]
    for number in (1, 2, 3):
        error = np.abs(frame[f"controller.qN{number}"].to_numpy()[1:] - frame[f"plant.q{number}"].to_numpy()[:-1])
        own = axis == number
        ends = np.flatnonzero(own & ~np.append(own[1:], False))  # the cut-off slot at 7.5 s counts
        streamed = tracking.slot_end_errors()[number]
        assert streamed["slots"] == ends.size
        assert streamed["max"] == float(np.max(error[ends]))
        assert streamed["last"] == float(error[ends[-1]])
        assert tracking.rms()[number] == pytest.approx(float(np.sqrt(np.mean(error ** 2))), rel=1e-12)
    kept = [value for value in vars(tracking).values() if isinstance(value, np.ndarray)]
    assert all(value.size <= 3 for value in kept)  # nothing of the run is kept in memory


def test_the_run_summary_prints_slot_end_errors(system_file, tmp_path, capsys):
    assert main(["run", "--system", str(system_file), "--stop-time", "4.5", "--output", str(tmp_path / "r.csv"),
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "RMS tracking error" in text and "slot ends" in text
    lines = {line.split()[0]: line for line in text.splitlines() if line.startswith("  q")}
    assert set(lines) == {"q1", "q2", "q3"}
    assert all("(1)" in line for line in lines.values())  # one slot each by 4.5 s
