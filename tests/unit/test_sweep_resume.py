"""Resuming a sweep from a journal that was never compacted (a sweep killed before its
end): several rows for the same run, in either order.

The documented answer (docs/usage.md, orchestrator/tora/sweep/journal.py): a run is
redone only if none of its rows is ok; of several ok rows the last is kept.
"""

from __future__ import annotations

import json
import math

import pytest

from orchestrator.tora.sweep import sweep
from orchestrator.tora.sweep.journal import read_journal
from orchestrator.tora.sweep.plan import SystemInfo, plan_runs
from orchestrator.tora.sweep.spec import JOURNAL, SweepError, metric_columns


def ok_row(key: str, value: float, head: dict | None = None) -> dict:
    """An ok row as a worker writes it (with the planned run's leading columns)."""
    return {**(head or {}), "key": key, **dict.fromkeys(metric_columns(), value), "wall_time": 1.0, "sim_wall_time": 0.5,
            "worker": "tcp://127.0.0.1:1", "status": "ok"}


def failed_row(key: str, reason: str = "timeout (still running after 600 s)", head: dict | None = None) -> dict:
    return {**(head or {}), "key": key, **dict.fromkeys(metric_columns()), "wall_time": math.nan, "sim_wall_time": math.nan,
            "worker": "", "status": f"failed: {reason}"}


def write_journal(folder, rows) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / JOURNAL).write_text("".join(json.dumps(row) + "\n" for row in rows))


def test_an_ok_row_wins_over_failed_rows_in_either_order(tmp_path):
    write_journal(tmp_path, [
        failed_row("failed-then-ok"), ok_row("failed-then-ok", 1.0),
        ok_row("ok-then-failed", 2.0), failed_row("ok-then-failed", "worker lost"),
        ok_row("ok-failed-ok", 3.0), failed_row("ok-failed-ok"), ok_row("ok-failed-ok", 4.0),
        ok_row("ok-then-ok", 5.0), ok_row("ok-then-ok", 6.0),
        failed_row("failed-twice", "first"), failed_row("failed-twice", "second"),
        ok_row("once", 7.0),
    ])
    rows = read_journal(tmp_path)
    found = {key: (row["status"], row["mean_rms_whole_run"]) for key, row in rows.items()}
    assert found == {
        "failed-then-ok": ("ok", 1.0),
        "ok-then-failed": ("ok", 2.0),
        "ok-failed-ok": ("ok", 4.0),  # the last ok row
        "ok-then-ok": ("ok", 6.0),
        "failed-twice": ("failed: second", None),  # no ok row: the last failure, to be redone
        "once": ("ok", 7.0),
    }


def test_a_torn_ok_line_does_not_count_as_ok(tmp_path):
    write_journal(tmp_path, [failed_row("run")])
    with open(tmp_path / JOURNAL, "a") as stream:
        stream.write(json.dumps(ok_row("run", 1.0))[:-5])  # killed while writing it
    assert read_journal(tmp_path)["run"]["status"].startswith("failed")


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
