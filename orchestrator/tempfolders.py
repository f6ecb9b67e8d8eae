"""Temporary folders stamped with their owner, and the sweep-up of those whose owner died.

A process removes its temporary folders when it ends, unless it is SIGKILLed or
crashes: then they would stay forever.  So every folder made here carries its
owner in its name, ``<prefix>p<pid>s<start>n<pidns>-<random>`` (the process start
time from ``/proc/<pid>/stat`` guards against a reused PID, the PID namespace
against a TMPDIR shared with another container), and the first such folder a
process makes in a temporary folder is preceded by a sweep-up of it: every stamped
folder of this user whose owner is gone is removed, with one log line
(``orchestrator.tempfolders``, a warning) when that frees at least
:data:`REPORT_BYTES`.  A folder of a live process, of another user or of another
PID namespace is never touched.

:func:`private_temp_root` gives a piece of work (a build) a temporary folder of
its own for everything it and its compilers write (``tempfile`` and ``TMPDIR``
point into it), removed when it ends, also when SIGINT, SIGTERM or SIGHUP ends it.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .stopping import signals_deferred

__all__ = [
    "REPORT_BYTES",
    "is_alive",
    "make_temp_folder",
    "owner_stamp",
    "private_temp_root",
    "remove_tree",
    "sweep_up",
]

LOG = logging.getLogger(__name__)
#: A sweep-up that frees at least this much says so (docs/errors.md).
REPORT_BYTES = 10 * 1024 * 1024
#: <prefix>p<pid>s<start>n<pid namespace>-<random>; the prefix is lower-case words, each ending
#: in "-" (e.g. "orchestrator-fmu-"), with an optional leading "." for hidden folders.
STAMPED = re.compile(r"^\.?(?:[a-z0-9_]+-)+p(\d+)s(\d+)n(\d+)-[A-Za-z0-9_]+$")
#: (pid, temporary folder) swept so far: once per process and folder (a forked child, or a
#: build's private temporary folder, sweeps again).
_swept: set[tuple[int, str]] = set()


def _stat_fields(pid: int) -> list[str] | None:
    """The fields of /proc/<pid>/stat after the command name (which may hold spaces)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stream:
            text = stream.read().decode("ascii", "replace")
    except OSError:
        return None
    return text[text.rfind(")") + 2:].split()


def _pid_namespace() -> int | None:
    try:
        return int(re.sub(r"\D", "", os.readlink("/proc/self/ns/pid")))
    except (OSError, ValueError):
        return None


def owner_stamp(pid: int | None = None) -> str | None:
    """``p<pid>s<start>n<pidns>`` of a process (default: this one); None without /proc."""
    pid = os.getpid() if pid is None else pid
    fields, namespace = _stat_fields(pid), _pid_namespace()
    if fields is None or len(fields) < 20 or namespace is None:
        return None
    return f"p{pid}s{fields[19]}n{namespace}"


def is_alive(pid: int, start: int, namespace: int) -> bool:
    """Whether the process of a stamp may still exist: true unless it is provably gone
    (no such PID in our namespace, or the PID now belongs to a later process)."""
    if namespace != _pid_namespace():
        return True  # another container's process: we cannot tell
    fields = _stat_fields(pid)
    return fields is not None and len(fields) >= 20 and fields[19] == str(start)


def make_temp_folder(prefix: str, dir: str | Path | None = None) -> Path:
    """``tempfile.mkdtemp`` with the owner stamp in the name (prefix e.g. ``orchestrator-fmu-``);
    a process's first call per temporary folder sweeps that folder up first (a ``dir``
    of the caller's is the caller's to sweep: :func:`sweep_up`)."""
    where = (os.getpid(), tempfile.gettempdir())
    if where not in _swept:
        _swept.add(where)
        sweep_up(where[1])
    stamp = owner_stamp()
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{stamp}-" if stamp else prefix, dir=dir))


def _size(path: Path) -> int:
    total = 0
    for folder, _, files in os.walk(path):
        for name in files:
            try:
                total += os.lstat(os.path.join(folder, name)).st_size
            except OSError:
                pass
    return total


def sweep_up(folder: str | Path | None = None) -> tuple[int, int]:
    """Remove the stamped folders in ``folder`` (default: the temporary folder) whose
    owner is gone; returns (folders removed, bytes freed)."""
    folder = Path(folder if folder is not None else tempfile.gettempdir())
    removed = freed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0, 0
    for entry in entries:
        match = STAMPED.match(entry.name)
        if match is None:
            continue
        try:
            info = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if not entry.is_dir(follow_symlinks=False) or info.st_uid != os.getuid():
            continue
        if is_alive(*(int(group) for group in match.groups())):
            continue
        size = _size(Path(entry.path))
        remove_tree(Path(entry.path))
        if not os.path.lexists(entry.path):
            removed, freed = removed + 1, freed + size
    if freed >= REPORT_BYTES:
        LOG.warning("removed %d temporary folder%s of ended processes from %s (%.0f MB)",
                    removed, "" if removed == 1 else "s", folder, freed / 1e6)
    return removed, freed


def remove_tree(path: Path, attempts: int = 5) -> None:
    """Remove a folder; retried, since a process that is being stopped (a compiler's
    child) may still create a file in it while it is removed."""
    for _ in range(attempts):
        shutil.rmtree(path, ignore_errors=True)
        if not os.path.lexists(path):
            return


@contextmanager
def private_temp_root(prefix: str) -> Iterator[Path]:
    """A stamped temporary folder that ``tempfile`` and the ``TMPDIR`` of child
    processes (compilers) point into during the block; removed afterwards, whatever
    ends the block."""
    root = make_temp_folder(prefix)
    saved_tempdir, saved_variable = tempfile.tempdir, os.environ.get("TMPDIR")
    tempfile.tempdir = str(root)
    os.environ["TMPDIR"] = str(root)
    try:
        yield root
    finally:
        with signals_deferred():
            tempfile.tempdir = saved_tempdir
            if saved_variable is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = saved_variable
            remove_tree(root)
