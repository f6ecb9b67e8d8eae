"""The sweep's tables, ``sweep.csv`` and ``sweep.parquet``, written without pandas.

Importing pandas costs a sweep command about a third of a second, as much as a second
worker gains on a short sweep, and nothing else in the client (or in a run) needs it.
pyarrow writes the Parquet file, but pyarrow imports pandas as soon as it builds an
array from Python or numpy values (``pandas-shim.pxi``: every array constructor asks
whether its input is a pandas object, which imports pandas if it is installed).  Its
CSV reader does not, so the Parquet table is read by pyarrow from a CSV text of the
rows with every column's type given.  tests/unit/test_sweep_tables.py holds the premise
(pandas stays unimported) and the result (the CSV as ``DataFrame.to_csv(index=False)``
writes it, the Parquet types as a DataFrame of the rows has them, values exact).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .spec import CSV_FILE, PARQUET_FILE

__all__ = ["Table", "plain", "write_tables"]


def plain(value):
    """A numpy scalar as the Python value (for JSON and for typing a column)."""
    return value.item() if isinstance(value, np.generic) else value


def _is_null(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _typed(values: list) -> tuple[str, list]:
    """A column's kind (float, int, bool, str or null) and its values in that kind,
    None for a missing value: pandas' typing of a column built from Python values
    (ints with a gap become floats, differently typed values become strings)."""
    present = [v for v in values if not _is_null(v)]
    kinds = {type(v) for v in present}
    gaps = len(present) < len(values)
    if not kinds:
        return ("null", values) if all(v is None for v in values) else ("float", [None] * len(values))
    if kinds == {bool}:
        return "bool", [None if _is_null(v) else v for v in values]
    if kinds == {int} and not gaps:
        return "int", values
    if kinds <= {int, float}:
        return "float", [None if _is_null(v) else float(v) for v in values]
    if kinds == {str}:
        return "str", [None if _is_null(v) else v for v in values]
    return "str", [None if _is_null(v) else str(v) for v in values]


def _csv_cell(kind: str, value) -> str:
    """A cell of sweep.csv: what pandas' to_csv writes (floats by repr, nothing for a gap)."""
    if value is None:
        return ""
    return repr(value) if kind == "float" else str(value)


def _arrow_cell(kind: str, value) -> str:
    """A cell of the text pyarrow reads: strings always quoted, so that a gap (an empty
    unquoted cell) and an empty string stay apart and no string is taken for a number."""
    if kind == "str" and value is not None:
        return '"' + value.replace('"', '""') + '"'
    return _csv_cell(kind, value)


class Table:
    """The rows of a sweep in plan order, typed once for both files and for :attr:`frame`."""

    def __init__(self, rows: Sequence[Mapping[str, object]], columns: Sequence[str]) -> None:
        self.rows = [{name: plain(value) for name, value in row.items()} for row in rows]
        self.columns = list(columns)
        self.kinds: dict[str, str] = {}
        self.values: dict[str, list] = {}
        for name in self.columns:
            kind, values = _typed([row.get(name) for row in self.rows])
            self.kinds[name], self.values[name] = kind, values

    def __len__(self) -> int:
        return len(self.rows)

    def _cells(self, cell):
        """Each row's cells, made by ``cell(kind, value)``."""
        kinds = [self.kinds[name] for name in self.columns]
        columns = [self.values[name] for name in self.columns]
        for index in range(len(self.rows)):
            yield [cell(kind, column[index]) for kind, column in zip(kinds, columns)]

    def arrow(self):
        """The table as a pyarrow Table (see the module docstring for why through CSV text)."""
        import io

        import pyarrow as pa
        import pyarrow.csv as pacsv

        types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string(), "null": pa.null()}
        lines = [",".join(_arrow_cell("str", name) for name in self.columns)]
        lines += [",".join(cells) for cells in self._cells(_arrow_cell)]
        options = pacsv.ConvertOptions(
            column_types={name: types[self.kinds[name]] for name in self.columns},
            null_values=[""], true_values=["True"], false_values=["False"],
            strings_can_be_null=True, quoted_strings_can_be_null=False,
        )
        text = io.BytesIO(("\n".join(lines) + "\n").encode("utf-8"))
        return pacsv.read_csv(text, parse_options=pacsv.ParseOptions(newlines_in_values=True),
                              convert_options=options)

    def frame(self):
        """The table as a pandas DataFrame (what ``pandas.read_parquet`` of sweep.parquet gives)."""
        return self.arrow().to_pandas()

    def write_csv(self, path: Path) -> None:
        with open(path, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream, lineterminator="\n")
            writer.writerow(self.columns)
            writer.writerows(self._cells(_csv_cell))


def write_tables(table: Table, out_dir: Path) -> tuple[Path, Path]:
    """sweep.csv and sweep.parquet (each written to a .part file, then renamed)."""
    import pyarrow.parquet as pq

    csv_path, parquet = out_dir / CSV_FILE, out_dir / PARQUET_FILE
    table.write_csv(csv_path.with_name(csv_path.name + ".part"))
    csv_path.with_name(csv_path.name + ".part").replace(csv_path)
    pq.write_table(table.arrow(), parquet.with_name(parquet.name + ".part"))
    parquet.with_name(parquet.name + ".part").replace(parquet)
    return csv_path, parquet
