"""tora-cosim sweep --resume on real runs from journals that were not compacted."""

from __future__ import annotations

import json

import pytest

from orchestrator.tora.sweep import sweep
from orchestrator.tora.sweep.plan import SystemInfo, plan_runs
from orchestrator.tora.sweep.spec import JOURNAL, SweepError
from tests.journals import failed_row, ok_row, write_journal


def test_resuming_an_uncompacted_journal_redoes_no_run_that_has_an_ok_row(system_file, tmp_path):
    """Both orders for the same runs, then a resume: nothing to execute (no cluster is
    even reachable here), the ok rows are the table, and the journal is compacted."""
    grid = {"controller.Lambda": [3.0, 4.0]}
    runs = plan_runs(SystemInfo.read(system_file), grid=grid, stop_time=1.0).runs
    assert len(runs) == 2
    (first, first_head), (second, second_head) = ((run.key, run.head) for run in runs)
    out = tmp_path / "resume"
    write_journal(out, [
        failed_row(first, head=first_head), ok_row(first, 0.25, first_head),
        ok_row(second, 0.5, second_head), failed_row(second, "worker lost", second_head),
    ])
    # A run that had to be redone would try this address and fail the sweep within a second.
    result = sweep(system_file, grid=grid, stop_time=1.0, out=out, scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)
    assert (result.executed, result.reused, result.failed) == (0, 2, 0)
    frame = result.frame.set_index("key")
    assert list(frame.loc[[first, second], "mean_rms_whole_run"]) == [0.25, 0.5]
    assert set(frame["status"]) == {"ok"}
    compacted = [json.loads(line) for line in (out / JOURNAL).read_text().splitlines()]
    assert sorted((row["key"], row["status"]) for row in compacted) == sorted([(first, "ok"), (second, "ok")])


def test_a_run_whose_rows_all_failed_is_redone(system_file, tmp_path):
    """The other side: with no ok row the run is pending, so the sweep needs a cluster
    (an unreachable one here: a one-line error, nothing executed)."""
    grid = {"controller.Lambda": [3.0]}
    (run,) = plan_runs(SystemInfo.read(system_file), grid=grid, stop_time=1.0).runs
    out = tmp_path / "redo"
    write_journal(out, [ok_row("another run", 1.0), failed_row(run.key, head=run.head),
                        failed_row(run.key, head=run.head)])
    with pytest.raises(SweepError, match="tcp://127.0.0.1:9: cannot connect"):
        sweep(system_file, grid=grid, stop_time=1.0, out=out, scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)
