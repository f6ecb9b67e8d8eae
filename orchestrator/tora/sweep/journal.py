"""The journal of finished runs, from which a sweep resumes."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Mapping

from .spec import JOURNAL, PARQUET_FILE
from .tables import plain

__all__ = ["Journal", "compact_journal", "read_journal"]

LOG = logging.getLogger("tora_cosim.sweep")


def read_journal(out_dir: Path, quiet: bool = False) -> dict[str, dict]:
    """key -> its row: the last ok row written for it, else its last row (a torn last
    line is skipped; ``quiet``: no warning about damaged lines, for a second reading).

    A run is a deterministic function of its key, so once a row of it is ok, a later
    failed row (a timeout, a lost worker, journals of two folders appended) does not
    undo that result: in any order of its rows, a run is redone only if none is ok."""
    rows: dict[str, dict] = {}
    journal = out_dir / JOURNAL
    if journal.exists():
        skipped = []
        with open(journal, "rb") as stream:
            for number, line in enumerate(stream, start=1):
                row = _journal_row(line)
                if row is None:
                    skipped.append(number)
                elif row.get("status") == "ok" or rows.get(row["key"], {}).get("status") != "ok":
                    rows[row["key"]] = row
        if skipped and not quiet:
            LOG.warning("%s: %d damaged or incomplete line(s) ignored (first: line %d); those runs are redone",
                        journal, len(skipped), skipped[0])
    elif (out_dir / PARQUET_FILE).exists():
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(out_dir / PARQUET_FILE).to_pylist()
        except Exception as error:
            LOG.warning("%s: not read (%s); nothing to resume", out_dir / PARQUET_FILE, error)
            return rows
        for row in table:
            if "key" in row:
                rows[str(row["key"])] = {k: plain(v) for k, v in row.items()}
    return rows


def _journal_row(line: bytes) -> dict | None:
    """A journal line as a row, or None for anything that is not one of ours: a torn
    last line, bad UTF-8, JSON that is not an object, a key that is not a string, a
    metric that is not a number."""
    from .spec import numeric_columns

    if not line.endswith(b"\n"):
        return None
    try:
        row = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(row, dict) or not isinstance(row.get("key"), str) or not isinstance(row.get("status", ""), str):
        return None
    for name in numeric_columns():
        value = row.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            return None
    return row


class Journal:
    """Appends one JSON line per finished run, flushed at once."""

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / JOURNAL
        self._stream = open(self.path, "a", encoding="utf-8")
        if self._stream.tell() > 0:  # a torn last line (a killed sweep) must not swallow the next row
            with open(self.path, "rb") as stream:
                stream.seek(-1, 2)
                if stream.read(1) != b"\n":
                    self._stream.write("\n")
                    self._stream.flush()

    def append(self, row: Mapping[str, object]) -> None:
        self._stream.write(json.dumps({k: plain(v) for k, v in row.items()}) + "\n")
        self._stream.flush()

    def close(self) -> None:
        self._stream.close()


def compact_journal(out_dir: Path, rows: Mapping[str, dict]) -> None:
    path = out_dir / JOURNAL
    partial = path.with_name(path.name + ".part")
    with open(partial, "w", encoding="utf-8") as stream:
        for row in rows.values():
            stream.write(json.dumps({k: plain(v) for k, v in row.items()}) + "\n")
    partial.replace(path)
