"""Results folders that are complete or say they are not.

A command that writes a folder of results (``reproduce``, ``reproduce --stability-map``)
first writes an ``INCOMPLETE`` marker and removes what an earlier run left there (its
summary, metrics and figures would otherwise sit beside new partial runs), and removes
the marker only once everything, the summary last, is written.  A run that is
interrupted or fails leaves the marker, with a line saying how and while doing what.
"""

from __future__ import annotations

import os
import signal
import time as clock
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

from ..stopping import STOP_SIGNALS_RECEIVED

__all__ = ["INCOMPLETE", "Stage", "incomplete_until_done", "write_whole"]

#: The marker's name.
INCOMPLETE = "INCOMPLETE"


class Stage:
    """What the command is doing, for the marker's last line."""

    def __init__(self, doing: str) -> None:
        self.doing = doing


@contextmanager
def incomplete_until_done(folder: Path, stale: Iterable[Path], command: str, first_stage: str) -> Iterator[Stage]:
    """Mark ``folder`` incomplete and remove the ``stale`` files; yield a :class:`Stage`
    to update; remove the marker when the block ends normally.  An interruption (also
    one a C extension turned into another error) is re-raised as KeyboardInterrupt
    that names the marker."""
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / INCOMPLETE
    write_whole(marker, (
        f"'{command}' (process {os.getpid()}) started writing this folder at {clock.strftime('%Y-%m-%d %H:%M:%S')}.\n"
        "Until this file is gone the folder is incomplete: its summary is written last, and the CSVs,\n"
        "metrics and figures here may be missing or partial. The command removes this file when it\n"
        "has finished; a line below says how it ended if it did not finish.\n"))
    for path in stale:
        path.unlink(missing_ok=True)
    stage = Stage(first_stage)
    try:
        yield stage
    except BaseException as error:
        if STOP_SIGNALS_RECEIVED and not isinstance(error, KeyboardInterrupt):  # one that surfaced as another error
            error = KeyboardInterrupt(f"stopped by signal {signal.Signals(STOP_SIGNALS_RECEIVED[0]).name}")
        _note_end(marker, error, stage.doing)
        if isinstance(error, KeyboardInterrupt):
            reason = f"{error}; " if str(error) else ""
            raise KeyboardInterrupt(f"{reason}{folder}/ is incomplete, see {marker}") from None
        raise
    marker.unlink(missing_ok=True)


def _note_end(marker: Path, error: BaseException, doing: str) -> None:
    """Say in the marker how the command ended (best effort: the error itself matters more)."""
    if isinstance(error, KeyboardInterrupt):
        how = f"interrupted ({error})" if str(error) else "interrupted"
    else:
        how = f"failed ({type(error).__name__}: {error})"
    try:
        with marker.open("a") as stream:
            stream.write(f"{clock.strftime('%Y-%m-%d %H:%M:%S')}: {how} while {doing}; no summary.\n")
    except OSError:
        pass


def write_whole(path: Path, text: str) -> None:
    """Write ``path`` so that it is never seen half-written (a temporary file renamed)."""
    partial = path.with_name(f".{path.name}.part")
    try:
        partial.write_text(text)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
