"""What a result file must look like after any fault: whole rows only
(tests/reliability/test_reliability_output.py, tests/unit/test_csv_writer.py)."""

from __future__ import annotations


def assert_whole_rows(data: bytes, columns: int, parse: bool = True) -> int:
    """Every line a complete row of ``columns`` numbers (``parse``: each field read as a
    number, else only the last line's); returns the number of rows."""
    assert data.endswith(b"\n"), f"the file ends inside a row: {data[-80:]!r}"
    lines = data.split(b"\n")[:-1]
    assert lines[0].count(b",") == columns - 1
    assert {line.count(b",") for line in lines} == {columns - 1}
    for line in lines[1:] if parse else lines[1:][-1:]:
        [float(field) for field in line.split(b",")]
    return len(lines) - 1
