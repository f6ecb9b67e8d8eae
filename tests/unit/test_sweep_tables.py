"""The sweep's tables without pandas (orchestrator/tora/sweep/tables.py): sweep.csv as
pandas' to_csv writes it, sweep.parquet typed as a DataFrame of the rows, every value
exact, and pandas never imported on the way."""

from __future__ import annotations

import math
import random
import struct
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from orchestrator.tora.sweep.tables import Table, write_tables

COLUMNS = ["key", "x", "n", "gappy_int", "flag", "name", "mixed", "nothing", "all_nan"]
ROWS = [
    {"key": "a", "x": 1.5, "n": 3, "gappy_int": 1, "flag": True, "name": "", "mixed": 1, "nothing": None,
     "all_nan": float("nan")},
    {"key": 'quote " comma , newline \n end', "x": float("inf"), "n": np.int64(4), "gappy_int": None,
     "flag": None, "name": None, "mixed": "one", "all_nan": float("nan")},
    {"key": "NA", "x": -0.0, "n": 5, "gappy_int": 7, "flag": np.bool_(False), "name": "nan", "mixed": 2.5,
     "nothing": None, "all_nan": float("nan")},
    {"key": "1.5", "x": 5e-324, "n": 6, "flag": False, "name": "x,y", "mixed": True, "nothing": None},
    {"key": "é", "x": np.float64(1.2345678901234567e16), "n": 7, "gappy_int": 2, "flag": True, "name": "plain",
     "mixed": None, "nothing": None, "all_nan": float("nan")},
]


def test_the_csv_is_what_pandas_writes(tmp_path):
    table = Table(ROWS, COLUMNS)
    table.write_csv(tmp_path / "ours.csv")
    # pandas' own typing of "mixed" (object) is turned into strings as the sweep always did.
    frame = pd.DataFrame([{k: (str(v) if k == "mixed" and v is not None else v) for k, v in row.items()}
                          for row in ROWS], columns=COLUMNS)
    frame.to_csv(tmp_path / "pandas.csv", index=False)
    assert (tmp_path / "ours.csv").read_text(encoding="utf-8") == (tmp_path / "pandas.csv").read_text(encoding="utf-8")


def test_the_parquet_types_and_values(tmp_path):
    table = Table(ROWS, COLUMNS)
    write_tables(table, tmp_path)
    read = pq.read_table(tmp_path / "sweep.parquet")
    types = {field.name: str(field.type) for field in read.schema}
    assert types == {"key": "string", "x": "double", "n": "int64", "gappy_int": "double", "flag": "bool",
                     "name": "string", "mixed": "string", "nothing": "null", "all_nan": "double"}
    rows = read.to_pylist()
    assert [row["key"] for row in rows] == [row["key"] for row in ROWS]  # "NA" and "1.5" stay strings
    assert [row["name"] for row in rows] == ["", None, "nan", "x,y", "plain"]  # "" is not a gap
    assert [row["mixed"] for row in rows] == ["1", "one", "2.5", "True", None]
    assert [row["flag"] for row in rows] == [True, None, False, False, True]
    assert [row["gappy_int"] for row in rows] == [1.0, None, 7.0, None, 2.0]
    assert rows[1]["x"] == math.inf and math.copysign(1.0, rows[2]["x"]) == -1.0 and rows[3]["x"] == 5e-324
    assert all(row["all_nan"] is None for row in rows)
    assert table.frame().equals(pd.read_parquet(tmp_path / "sweep.parquet"))


def test_doubles_survive_bit_for_bit(tmp_path):
    generator = random.Random(7)
    values = [struct.unpack("<d", struct.pack("<Q", generator.getrandbits(64)))[0] for _ in range(3000)]
    values = [v for v in values if math.isfinite(v)] + [0.1, 1 / 3, 2.0**-1074, 1.7976931348623157e308]
    table = Table([{"v": v} for v in values], ["v"])
    write_tables(table, tmp_path)
    read = pq.read_table(tmp_path / "sweep.parquet").column("v").to_pylist()
    assert [struct.pack("<d", v) for v in read] == [struct.pack("<d", v) for v in values]
    cells = (tmp_path / "sweep.csv").read_text().splitlines()[1:]
    assert [struct.pack("<d", float(v)) for v in cells] == [struct.pack("<d", v) for v in values]


def test_writing_the_tables_imports_no_pandas(tmp_path):
    """The premise of tables.py: pyarrow's CSV reader and Parquet writer leave pandas alone."""
    script = (
        "import sys\n"
        "from pathlib import Path\n"
        "from orchestrator.tora.sweep.tables import Table, write_tables\n"
        f"write_tables(Table([{{'a': 1.0, 'b': 'x', 'c': True, 'd': 2}}], ['a', 'b', 'c', 'd']), Path({str(tmp_path)!r}))\n"
        "assert 'pandas' not in sys.modules, 'writing the tables imported pandas'\n"
    )
    completed = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    assert (tmp_path / "sweep.parquet").exists() and (tmp_path / "sweep.csv").exists()
