"""The master's output interval on the built FMUs: fewer rows, the same steps."""

import pytest

from orchestrator.master import MasterError


def test_output_interval_thins_rows_but_not_steps(system_file, tmp_path):
    from orchestrator.api import simulate

    frame = simulate(system_file, stop_time=1.0, output_interval=0.01, output=tmp_path / "thin.csv")
    assert len(frame) == 101 and frame["time"].iloc[1] == pytest.approx(0.01)
    assert sum(1 for _ in open(tmp_path / "thin.csv")) == 102
    full = simulate(system_file, stop_time=1.0)
    assert frame["plant.q1"].iloc[-1] == full["plant.q1"].iloc[-1]  # same 1 ms steps underneath
    with pytest.raises(MasterError, match="whole number"):
        simulate(system_file, stop_time=1.0, output_interval=0.0015)
