"""Result files that cannot be corrupted: whole lines only, one writer at a time.

Why a killed run never leaves half a row (Linux, file systems that write through the
page cache: ext4, XFS, tmpfs, ...).  A ``write(2)`` to a regular file copies the
data into the page cache one page (or one page-aligned folio) at a time and checks
for a fatal signal before each page (``generic_perform_write`` in mm/filemap.c:
``if (fatal_signal_pending(current)) { status = -EINTR; break; }``; iomap's buffered
write does the same per folio).  So SIGKILL can cut a write only at a file offset
that is a multiple of the page size, never inside a page.  The writer therefore
places the lines so that no line crosses such a boundary: when the next line would,
the line before it is padded with spaces up to the boundary (CSV readers take
``1.5   `` as 1.5; about 4 % more bytes).  Every place where the kernel may stop a
write is then the end of a line, whatever the batch size.

What is left: a line longer than a page (a system with thousands of columns) must
cross a boundary, and a copy that faults half-way (the kernel evicting the freshly
written source buffer under extreme memory pressure) can end a write inside a page.
For these the readers (:mod:`orchestrator.csvreader`, which ``check`` streams results
with, and :func:`read_complete_lines`) refuse a file whose last line has no newline
instead of using it.

Other faults of the file (disk full, an I/O error) end the run with
:class:`~orchestrator.protocol.OutputFailed`; the file is cut back to its last
complete line and closed.  An exclusive ``flock`` on the file is held while a run
writes, so a second run into the same file is refused before it truncates anything.
"""

from __future__ import annotations

import errno
import fcntl
import mmap
import os
import time as clock
from pathlib import Path
from typing import Sequence

import numpy as np

from .protocol import MasterError, OutputFailed

__all__ = ["CsvWriter", "LockedFile", "PAGE_SIZE", "csv_header", "read_complete_lines"]

#: The unit in which the kernel copies a write into the page cache.
PAGE_SIZE = mmap.PAGESIZE


def csv_header(names: Sequence[str]) -> str:
    """The quoted header line (RFC 4180: a ``"`` in a name is doubled); names with a
    line break or another control character are refused (one line = one row)."""
    for name in names:
        if any(ord(character) < 32 for character in name):
            raise MasterError(f"column {name!r}: a name with a line break or control character cannot be a CSV column")
    return ",".join('"' + name.replace('"', '""') + '"' for name in names) + "\n"


class LockedFile:
    """A file opened for writing under an exclusive, non-blocking ``flock``.

    With ``truncate`` the file is emptied only once the lock is held; a second
    writer gets a one-line MasterError naming the file.  A device or FIFO (e.g.
    ``/dev/null``) is written as it is, without a lock.  Any error opening it (a
    directory, a read-only file system, a missing parent that is a file, a name too
    long) is a one-line MasterError as well."""

    def __init__(self, path: Path, truncate: bool = True, what: str = "result file") -> None:
        self.path = Path(path)
        if not str(path):
            raise MasterError(f"the {what} needs a name")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as error:
            raise MasterError(f"{self.path}: cannot write the {what} ({error.strerror or error})") from None
        import stat

        if not stat.S_ISREG(os.fstat(self.fd).st_mode):
            return  # a device or pipe (/dev/null, a FIFO): nothing to lock or truncate
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if truncate:
                os.ftruncate(self.fd, 0)
        except OSError as error:
            os.close(self.fd)
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise MasterError(f"{self.path}: another run is writing this {what}; choose another name") from None
            raise MasterError(f"{self.path}: cannot write the {what} ({error.strerror or error})") from None

    def close(self) -> None:
        """Close (and so unlock) the file; safe to call twice."""
        fd, self.fd = self.fd, -1
        if fd >= 0:
            os.close(fd)


class CsvWriter:
    """Writes ``"time","instance.variable",...`` and one row per step.

    Rows are formatted as complete lines and written a batch per ``os.write``,
    placed so that the kernel can cut a write only at a line end (see the module
    docstring): a run killed at any moment, even by SIGKILL, leaves a CSV whose every
    line is a complete row.  One formatted line is held back until the next batch
    (its padding depends on the line after it); it is written when the run ends.
    Batches go out at least every ``flush_seconds``.  With ``decimation`` n only
    every n-th step's row (and the last) is written.  Reals are written with ``repr``
    (round-trip exact), Integers and Booleans as integers.
    """

    def __init__(self, path: Path, flush_seconds: float = 0.5, batch_rows: int = 2000, decimation: int = 1,
                 page_size: int = PAGE_SIZE) -> None:
        if decimation < 1:
            raise ValueError("decimation must be >= 1")
        self.path = Path(path)
        self.decimation = decimation
        self.flush_seconds = flush_seconds
        self.batch_rows = batch_rows
        self.page_size = page_size
        self._file: LockedFile | None = None
        self._pending: list[str] = []
        self._offset = 0  # bytes in the file, all of them complete lines
        self._failed = False
        self.rows_written = 0

    def started(self, columns: Sequence[str], types: Sequence[str], time: float, values: np.ndarray, total_steps: int) -> None:
        header = csv_header(("time", *columns))
        self._file = LockedFile(self.path)
        self._offset = 0
        fields = ["%r"] + ["%r" if kind == "Real" else "%d" for kind in types]
        self._format = ",".join(fields) + "\n"
        self._pending = [header]
        self._header_pending = True
        self._last_flush = clock.monotonic()
        self._total_steps = total_steps
        self.stepped(0, time, values)

    def stepped(self, step: int, time: float, values: np.ndarray) -> None:
        if step % self.decimation and step != self._total_steps:
            return
        pending = self._pending
        pending.append(self._format % (time, *values.tolist()))
        if len(pending) >= self.batch_rows or clock.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows but the last one (held back for its padding)."""
        self._write(final=False)
        self._last_flush = clock.monotonic()

    def _write(self, final: bool) -> None:
        if self._file is None or self._failed or not self._pending:
            return
        lines = [line.encode() for line in self._pending]
        held = None if final else lines.pop()
        if not lines:
            self._pending = [held.decode()]
            return
        data = self._placed(lines, held)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._file.fd, view):]
        except OSError as error:
            self._fail(error)
        rows = len(lines) - (1 if self._header_pending else 0)
        self._header_pending = False
        self.rows_written += rows
        self._offset += len(data)
        self._pending = [] if held is None else [held.decode()]

    def _placed(self, lines: list[bytes], following: bytes | None) -> bytes:
        """The lines joined, a line padded wherever the line after it would cross a page
        boundary (a line longer than a page cannot be helped; see the module docstring).
        Works page by page, not line by line: one look per page boundary."""
        data = b"".join(lines)
        page = self.page_size
        out: list[bytes] = []  # pieces that each end with a line end
        start, position = 0, self._offset  # data[start] goes to file offset position
        while True:
            cut = start + page - position % page  # index of the next page boundary in data
            if cut >= len(data):
                break
            if data[cut - 1] == 10:  # the boundary is a line end already
                out.append(data[start:cut])
                position, start = position + cut - start, cut
                continue
            line_start = max(data.rfind(b"\n", start, cut) + 1, start)  # the line across the boundary
            line_end = data.index(b"\n", cut) + 1
            if line_start > start:
                out.append(data[start:line_start])
                position, start = position + line_start - start, line_start
            room = -position % page
            if out and line_end - line_start <= page:
                out[-1] = out[-1][:-1] + b" " * room + b"\n"  # the line now starts on the boundary
                position += room
                continue
            out.append(data[start:line_end])  # the first line of this write, or longer than a page
            position, start = position + line_end - start, line_end
        if start < len(data):
            out.append(data[start:])
            position += len(data) - start
        room = -position % page
        if following is not None and out and room and room < len(following) <= page:
            out[-1] = out[-1][:-1] + b" " * room + b"\n"
        return b"".join(out)

    def _fail(self, error: OSError) -> None:
        """Cut the file back to its last complete line, close it, raise OutputFailed."""
        self._failed = True
        self._pending = []
        file, self._file = self._file, None
        try:
            os.ftruncate(file.fd, self._offset)
        except OSError:
            pass
        finally:
            file.close()
        raise OutputFailed(f"{self.path}: {error.strerror or error}; the {self.rows_written} rows before are complete")

    def finished(self, error: BaseException | None) -> None:
        """Write everything left and close the file (also after a failed run: the rows
        so far are kept); a write error here raises OutputFailed unless another error
        is already on its way."""
        try:
            self._write(final=True)
        except OutputFailed:
            if error is None:
                raise
        finally:
            if self._file is not None:
                self._file.close()
                self._file = None


def open_result_file(path: Path):
    """A result file opened for binary reading, or a one-line MasterError: missing, not
    a regular file (a folder, a FIFO that would block), or unreadable."""
    import stat

    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise MasterError(f"{path}: no such file") from None
    except OSError as error:
        raise MasterError(f"{path}: cannot read it ({error.strerror or error})") from None
    if not stat.S_ISREG(info.st_mode):
        raise MasterError(f"{path}: not a regular file")
    try:
        return open(path, "rb")
    except OSError as error:
        raise MasterError(f"{path}: cannot read it ({error.strerror or error})") from None


def read_complete_lines(path: Path) -> bytes:
    """The bytes of a result file, refused (one line) if it is not a regular file or its
    last line is incomplete (a run killed inside a line longer than a page)."""
    path = Path(path)
    with open_result_file(path) as handle:
        try:
            data = handle.read()
        except OSError as error:
            raise MasterError(f"{path}: cannot read it ({error.strerror or error})") from None
    if data and not data.endswith(b"\n"):
        line = data.count(b"\n") + 1
        raise MasterError(f"{path}: line {line} is incomplete (the file ends inside a row: a run killed while writing?)")
    return data
