"""The journal of finished runs (resume) and the sweep's tables."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .spec import CSV_FILE, JOURNAL, PARQUET_FILE

__all__ = ["Journal", "compact_journal", "read_journal", "table", "write_tables"]

LOG = logging.getLogger("tora_cosim.sweep")


def read_journal(out_dir: Path) -> dict[str, dict]:
    """key -> the last row written for it (a torn last line is skipped)."""
    rows: dict[str, dict] = {}
    journal = out_dir / JOURNAL
    if journal.exists():
        skipped = []
        with open(journal, "rb") as stream:
            for number, line in enumerate(stream, start=1):
                row = _journal_row(line)
                if row is None:
                    skipped.append(number)
                else:
                    rows[row["key"]] = row
        if skipped:
            LOG.warning("%s: %d damaged or incomplete line(s) ignored (first: line %d); those runs are redone",
                        journal, len(skipped), skipped[0])
    elif (out_dir / PARQUET_FILE).exists():
        import pandas as pd

        try:
            table = pd.read_parquet(out_dir / PARQUET_FILE)
        except Exception as error:
            LOG.warning("%s: not read (%s); nothing to resume", out_dir / PARQUET_FILE, error)
            return rows
        for row in table.to_dict("records"):
            if "key" in row:
                rows[str(row["key"])] = {k: _plain(v) for k, v in row.items()}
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


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    return value


class Journal:
    """Appends one JSON line per finished run, flushed at once."""

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / JOURNAL
        self._stream = open(self.path, "a", encoding="utf-8")

    def append(self, row: Mapping[str, object]) -> None:
        self._stream.write(json.dumps({k: _plain(v) for k, v in row.items()}) + "\n")
        self._stream.flush()

    def close(self) -> None:
        self._stream.close()


def compact_journal(out_dir: Path, rows: Mapping[str, dict]) -> None:
    path = out_dir / JOURNAL
    partial = path.with_name(path.name + ".part")
    with open(partial, "w", encoding="utf-8") as stream:
        for row in rows.values():
            stream.write(json.dumps({k: _plain(v) for k, v in row.items()}) + "\n")
    partial.replace(path)


def table(rows: Sequence[Mapping[str, object]], columns: Sequence[str]):
    import pandas as pd

    frame = pd.DataFrame(list(rows), columns=list(columns))
    for name in frame.columns:
        if frame[name].dtype == object:
            kinds = {type(v) for v in frame[name] if v is not None and not (isinstance(v, float) and math.isnan(v))}
            if len(kinds) > 1:  # e.g. a String column from differently typed values: Parquet needs one type
                frame[name] = frame[name].map(lambda v: None if v is None else str(v))
    return frame


def write_tables(frame, out_dir: Path) -> tuple[Path, Path]:
    """sweep.csv and sweep.parquet (each written to a .part file, then renamed)."""
    csv, parquet = out_dir / CSV_FILE, out_dir / PARQUET_FILE
    frame.to_csv(csv.with_name(csv.name + ".part"), index=False)
    csv.with_name(csv.name + ".part").replace(csv)
    frame.to_parquet(parquet.with_name(parquet.name + ".part"), engine="pyarrow", index=False)
    parquet.with_name(parquet.name + ".part").replace(parquet)
    return csv, parquet
