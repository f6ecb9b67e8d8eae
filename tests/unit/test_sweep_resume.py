"""Resuming a sweep from a journal that was never compacted (a sweep killed before its
end): several rows for the same run, in either order.

The documented answer (docs/usage.md, orchestrator/tora/sweep/journal.py): a run is
redone only if none of its rows is ok; of several ok rows the last is kept.
"""

from __future__ import annotations

import json

from orchestrator.tora.sweep.journal import read_journal
from orchestrator.tora.sweep.spec import JOURNAL
from tests.journals import failed_row, ok_row, write_journal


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
