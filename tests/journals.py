"""Sweep journal rows as workers write them, and a journal of such rows that was not
compacted (tests/unit/test_sweep_resume.py, tests/integration/test_sweep_resume_runs.py)."""

from __future__ import annotations

import json
import math

from orchestrator.tora.sweep.spec import JOURNAL, metric_columns


def ok_row(key: str, value: float, head: dict | None = None) -> dict:
    """An ok row as a worker writes it (with the planned run's leading columns)."""
    return {**(head or {}), "key": key, **dict.fromkeys(metric_columns(), value), "wall_time": 1.0, "sim_wall_time": 0.5,
            "worker": "tcp://127.0.0.1:1", "status": "ok"}


def failed_row(key: str, reason: str = "timeout (still running after 600 s)", head: dict | None = None) -> dict:
    return {**(head or {}), "key": key, **dict.fromkeys(metric_columns()), "wall_time": math.nan, "sim_wall_time": math.nan,
            "worker": "", "status": f"failed: {reason}"}


def write_journal(folder, rows) -> None:
    """The rows as the journal of a sweep killed before it compacted."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / JOURNAL).write_text("".join(json.dumps(row) + "\n" for row in rows))
