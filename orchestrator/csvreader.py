"""Result CSVs read in bounded memory, with a one-line answer for what is no result.

``check`` compares files of any size: a result is streamed a block of about
:data:`BLOCK_BYTES` at a time and never held whole, so memory stays flat in the file's
size (a 2 GB file costs what a 2 kB one does).  Every pass validates what it reads, so a
file is refused with one :class:`~orchestrator.protocol.MasterError` naming what it is:

* empty, compressed (gzip, zip, bzip2, xz, zstd, 7z: by their magic bytes), binary (a NUL
  byte, or bytes that are not UTF-8), a line longer than :data:`MAX_LINE_BYTES`;
* a header whose first column is not ``time`` or that names a column twice, a header
  without rows;
* a row with a field too few or too many, an empty line, a value that is not a number
  (``True``/``False``, as fmpy writes Booleans, count as 1 and 0), times that do not
  increase from row to row, and a last line without its newline (a run killed inside a
  line longer than a page, see :mod:`orchestrator.csvfile`).

Files that must be held whole (references: a few MB by the cross-check rules) are read
with :func:`read_whole`, which refuses more than :data:`MAX_WHOLE_BYTES` of values.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from .csvfile import open_result_file
from .protocol import MasterError

__all__ = ["BLOCK_BYTES", "MAX_LINE_BYTES", "MAX_WHOLE_BYTES", "ResultInfo", "columns_of", "read_result",
           "read_whole", "scan_result"]

BLOCK_BYTES = 1 << 20
#: A row longer than this (some 400,000 columns) is not a result of ours.
MAX_LINE_BYTES = 8 << 20
#: The values a file read whole (a reference) may have: 2 million float64s.
MAX_WHOLE_BYTES = 16 << 20

#: (magic bytes, what the file is); bzip2 also needs its block or end marker after "BZh1".
_MAGIC = (
    (b"\x1f\x8b", "a gzip-compressed file"),
    (b"PK\x03\x04", "a zip archive"),
    (b"PK\x05\x06", "a zip archive"),
    (b"\xfd7zXZ\x00", "an xz-compressed file"),
    (b"\x28\xb5\x2f\xfd", "a zstd-compressed file"),
    (b"7z\xbc\xaf\x27\x1c", "a 7z archive"),
)
_BZIP2 = re.compile(rb"BZh[1-9](1AY&SY|\x17rE8P\x90)")
_BOOLEANS = (("True", "1"), ("TRUE", "1"), ("true", "1"), ("False", "0"), ("FALSE", "0"), ("false", "0"))
_NOT_A_NUMBER = re.compile(r"could not convert string '(.*)' to float64 at row (\d+), column (\d+)")


def _what_compressed(start: bytes) -> str | None:
    for magic, what in _MAGIC:
        if start.startswith(magic):
            return what
    return "a bzip2-compressed file" if _BZIP2.match(start) else None


def _complete_lines(path: Path) -> Iterator[tuple[int, bytes]]:
    """(number of its first line, bytes of complete lines), about BLOCK_BYTES at a time."""
    handle = open_result_file(path)
    with handle:
        line, partial, first = 1, b"", True
        while True:
            try:
                chunk = handle.read(BLOCK_BYTES)
            except OSError as error:
                raise MasterError(f"{path}: cannot read it ({error.strerror or error})") from None
            if first:
                first = False
                if not chunk:
                    raise MasterError(f"{path}: the file is empty (no header, no rows)")
                compressed = _what_compressed(chunk)
                if compressed:
                    raise MasterError(f"{path}: {compressed}, not a CSV (decompress it first)")
            if not chunk:
                break
            data = partial + chunk if partial else chunk
            nul = chunk.find(b"\x00")
            if nul >= 0:
                at = line + data.count(b"\n", 0, len(partial) + nul)
                raise MasterError(f"{path}: a binary file, not a CSV (a NUL byte on line {at})")
            cut = data.rfind(b"\n") + 1
            if cut == 0:
                if len(data) > MAX_LINE_BYTES:
                    raise MasterError(f"{path}: line {line} is longer than {MAX_LINE_BYTES >> 20} MB: not a result "
                                      "file")
                partial = data
                continue
            yield line, data[:cut]
            line += data.count(b"\n", 0, cut)
            partial = data[cut:]
        if partial and line == 1:
            raise MasterError(f"{path}: no complete line (no row; the header, if it is one, has no line end)")
        if partial:
            raise MasterError(f"{path}: line {line} is incomplete (the file ends inside a row: a run killed while "
                              "writing?)")


def _decode(path: Path, line: int, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        at = line + data.count(b"\n", 0, error.start)
        raise MasterError(f"{path}: a binary file, not a CSV (line {at} is not UTF-8 text)") from None


def _header(path: Path, text: str) -> tuple[str, ...]:
    names = next(csv.reader([text.removeprefix("\ufeff").rstrip("\r\n")]), [])
    if not names or names[0] != "time":
        first = names[0] if names else ""
        raise MasterError(f"{path}: not a result file (the first column must be 'time', it is {first!r})")
    seen = set()
    for name in names:
        if name in seen:
            raise MasterError(f"{path}: the header names column {name!r} twice")
        seen.add(name)
    return tuple(names)


def _parse(path: Path, line: int, data: bytes, width: int) -> np.ndarray:
    """The rows of a block of complete lines as a float64 array (rows x width)."""
    text = _decode(path, line, data)
    rows = text.split("\n")
    rows.pop()  # after the last newline
    for offset, row in enumerate(rows):
        if not row.strip():
            raise MasterError(f"{path}: line {line + offset} is empty")
        fields = row.count(",") + 1
        if fields != width:
            raise MasterError(f"{path}: line {line + offset} has {fields} fields, the header {width}")
    for word, number in _BOOLEANS:
        if word in text:
            text = text.replace(word, number)
    try:
        values = np.loadtxt(io.StringIO(text), delimiter=",", dtype=np.float64, ndmin=2, comments=None)
    except ValueError as error:
        found = _NOT_A_NUMBER.search(str(error))
        where = f" (line {line + int(found[2])}: {found[1]!r})" if found else ""
        raise MasterError(f"{path}: has non-numeric values{where}") from None
    return values


def read_result(path: Path) -> tuple[tuple[str, ...], Iterator[tuple[int, np.ndarray]]]:
    """The column names of a result CSV and an iterator over its rows, a block at a time:
    (line number of the block's first row, float64 array of rows x columns).  The header
    is checked at once, everything else as the iterator reaches it."""
    path = Path(path)
    lines = _complete_lines(path)
    try:
        line, data = next(lines)
    except StopIteration:  # not reached: an empty file or a lone incomplete line is refused
        raise MasterError(f"{path}: the file is empty (no header, no rows)") from None
    end = data.index(b"\n") + 1
    names = _header(path, _decode(path, 1, data[:end]))

    def rows() -> Iterator[tuple[int, np.ndarray]]:
        previous, seen = None, 0
        blocks = [(2, data[end:])] if end < len(data) else []
        for number, block in _chain(blocks, lines):
            values = _parse(path, number, block, len(names))
            if not len(values):
                continue
            times = values[:, 0] if previous is None else np.concatenate(([previous], values[:, 0]))
            increasing = np.diff(times) > 0
            if not np.all(increasing):
                bad = int(np.argmin(increasing))
                first = number + bad - (previous is not None)
                raise MasterError(f"{path}: the time does not increase from line {first} to line {first + 1} "
                                  f"({float(times[bad])!r} -> {float(times[bad + 1])!r}: duplicated or out-of-order"
                                  " rows)")
            previous = values[-1, 0]
            seen += len(values)
            yield number, values
        if not seen:
            raise MasterError(f"{path}: a header without rows (no step was written: a run that failed or was "
                              "stopped before its first row?)")

    return names, rows()


def _chain(first: list, rest: Iterator) -> Iterator:
    yield from first
    yield from rest


@dataclass(frozen=True)
class ResultInfo:
    """What one pass over a result tells: its columns, rows, time span, the spacing of
    its first rows and each column's smallest and largest value."""

    path: Path
    names: tuple[str, ...]
    rows: int
    first_time: float
    last_time: float
    spacing: float
    minimum: np.ndarray
    maximum: np.ndarray

    def column(self, name: str) -> int:
        return self.names.index(name)


#: The rows whose median spacing ResultInfo.spacing is.
_SPACING_ROWS = 100_000


def scan_result(path: Path) -> ResultInfo:
    """Read a result once, validating it, in bounded memory."""
    path = Path(path)
    names, rows = read_result(path)
    count, first, last = 0, np.nan, np.nan
    minimum = np.full(len(names), np.inf)
    maximum = np.full(len(names), -np.inf)
    early: list[np.ndarray] = []
    for _, values in rows:
        if not count:
            first = float(values[0, 0])
        if count < _SPACING_ROWS:
            early.append(values[: _SPACING_ROWS - count, 0])
        count += len(values)
        last = float(values[-1, 0])
        minimum = np.minimum(minimum, values.min(axis=0))
        maximum = np.maximum(maximum, values.max(axis=0))
    times = np.concatenate(early)
    spacing = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    return ResultInfo(path, names, count, first, last, spacing, minimum, maximum)


def columns_of(path: Path, names: Sequence[str]) -> Iterator[np.ndarray]:
    """The named columns of a result, a block of rows at a time (time need not be one)."""
    header, rows = read_result(path)
    indices = [header.index(name) for name in names]
    for _, values in rows:
        yield values[:, indices]


def read_whole(path: Path, what: str = "reference") -> np.ndarray:
    """A small CSV (a reference) whole, as a structured array, time first; more than
    MAX_WHOLE_BYTES of values is refused (compare the larger file as the result)."""
    path = Path(path)
    names, rows = read_result(path)
    blocks, size = [], 0
    for _, values in rows:
        size += values.nbytes
        if size > MAX_WHOLE_BYTES:
            raise MasterError(f"{path}: more than {MAX_WHOLE_BYTES >> 20} MB of values; a {what} is read whole and"
                              " may not be larger (give the larger file as the result)")
        blocks.append(values)
    values = np.concatenate(blocks)
    del blocks
    dtype = np.dtype([(name, np.float64) for name in names])
    return np.rec.fromarrays(values.T, dtype=dtype)
