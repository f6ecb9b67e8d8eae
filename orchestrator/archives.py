"""Reading FMUs and SSPs as zip archives that stay inside themselves and within bounds.

* A name inside an archive (an entry, an SSP component's ``source``) is refused when
  it could reach outside the archive: absolute (``/x``), a drive letter or a URI
  scheme (``C:x``, ``file:x``), a backslash, an empty or ``..`` component.
* Sizes are checked before anything is read into memory or unpacked: the declared
  (uncompressed) size of every entry, and while inflating, the actual size, which a
  forged header may understate.  Limits: :data:`MAX_FMU_BYTES` (2 GiB unpacked per
  FMU, ``ORCHESTRATOR_MAX_FMU_BYTES``) and :data:`MAX_XML_BYTES` (64 MiB for a
  ``SystemStructure.ssd``, a parameter values file or a ``modelDescription.xml``,
  ``ORCHESTRATOR_MAX_XML_BYTES``); the environment variables take a number of bytes.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import zipfile
from pathlib import Path, PurePosixPath

from .environment import MAX_FMU_BYTES_VARIABLE, MAX_XML_BYTES_VARIABLE
from .literals import parse_real
from .protocol import MasterError

__all__ = [
    "MAX_FMU_BYTES", "MAX_XML_BYTES", "check_member_name", "extract_checked", "extracted", "limit", "read_member",
    "remove_extracted",
]

#: Default limits (bytes), each overridable by its environment variable.
MAX_FMU_BYTES = 2 * 1024**3
MAX_XML_BYTES = 64 * 1024**2
_LIMIT_VARIABLES = {MAX_FMU_BYTES: MAX_FMU_BYTES_VARIABLE, MAX_XML_BYTES: MAX_XML_BYTES_VARIABLE}
_CHUNK = 1 << 20
_DRIVE_OR_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def limit(default: int) -> int:
    """The limit in force for ``default`` (MAX_FMU_BYTES or MAX_XML_BYTES)."""
    variable = _LIMIT_VARIABLES[default]
    text = os.environ.get(variable, "").strip()
    if not text:
        return default
    try:
        number = parse_real(text, variable)
    except MasterError:
        number = math.nan
    if not math.isfinite(number):
        raise MasterError(f"{variable}={text!r}: expected a number of bytes")
    value = int(number)
    if value <= 0:
        raise MasterError(f"{variable}={text!r}: expected a positive number of bytes")
    return value


def check_member_name(name: str, archive: Path, what: str = "entry") -> str:
    """``name`` if it stays inside the archive, else a one-line MasterError."""
    reason = None
    if not name:
        reason = "is empty"
    elif "\\" in name:
        reason = "contains a backslash"
    elif name.startswith("/"):
        reason = "is an absolute path"
    elif _DRIVE_OR_SCHEME.match(name) or ":" in name:
        reason = "has a drive letter, a URI scheme or a ':'"
    elif any(part == ".." for part in name.split("/")):
        reason = "leads out of the archive ('..')"
    elif "\x00" in name:
        reason = "contains a NUL character"
    if reason is not None:
        raise MasterError(f"{archive}: {what} {name!r} {reason}; only paths inside the archive are allowed")
    return name


def _too_big(archive: Path, name: str, size: int, maximum: int, variable: str) -> MasterError:
    return MasterError(f"{archive}: {name} inflates to more than {maximum} bytes (at least {size});"
                       f" set {variable} to allow more")


def read_member(archive: zipfile.ZipFile, name: str, path: Path, maximum_default: int = MAX_XML_BYTES) -> bytes:
    """One entry's bytes, refused if its declared or actual size is over the limit."""
    maximum = limit(maximum_default)
    variable = _LIMIT_VARIABLES[maximum_default]
    info = archive.getinfo(name)
    if info.file_size > maximum:
        raise _too_big(path, name, info.file_size, maximum, variable)
    parts, total = [], 0
    with archive.open(info) as stream:
        while chunk := stream.read(min(_CHUNK, maximum + 1 - total)):
            parts.append(chunk)
            total += len(chunk)
            if total > maximum:
                raise _too_big(path, name, total, maximum, variable)
    return b"".join(parts)


def extract_checked(path: Path, folder: Path, members: list[str] | None = None,
                    maximum_default: int = MAX_FMU_BYTES) -> None:
    """Unpack ``members`` (default: all) of the zip at ``path`` into ``folder``: names
    checked, the declared total checked first, the actual bytes counted while
    inflating; anything wrong is a one-line MasterError (the folder may then hold a
    part, the caller removes it)."""
    maximum = limit(maximum_default)
    variable = _LIMIT_VARIABLES[maximum_default]
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist() if members is None else [archive.getinfo(name) for name in members]
            for info in infos:
                check_member_name(info.filename, path)
            declared = sum(info.file_size for info in infos)
            if declared > maximum:
                raise _too_big(path, "its content", declared, maximum, variable)
            total = 0
            for info in infos:
                target = folder.joinpath(*PurePosixPath(info.filename).parts)
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with archive.open(info) as source, open(target, "wb") as sink:
                    while chunk := source.read(_CHUNK):
                        total += len(chunk)
                        if total > maximum:
                            raise _too_big(path, "its content", total, maximum, variable)
                        sink.write(chunk)
                if info.external_attr >> 16 & 0o111:
                    target.chmod(0o755)
    except (zipfile.BadZipFile, EOFError, RuntimeError, ValueError, NotImplementedError, KeyError) as error:
        raise MasterError(f"{path}: damaged archive ({error})") from None
    except OSError as error:
        shutil.rmtree(folder, ignore_errors=True)
        raise MasterError(f"{path}: cannot unpack it into {folder} ({error.strerror or error})") from None


_EXTRACTED: dict[str, tuple[Path, int]] = {}  # content digest -> (folder, pid of the process that made it)
_CLEANUP_REGISTERED: dict[int, bool] = {}


#: Top-level folders of an FMU that no simulation reads (FMI 2.0 section 2.3 and the
#: layered standards' extra/): not extracted.  Our FMUs carry megabytes of reference
#: results in extra/, which every worker of a sweep would otherwise inflate first.
NOT_FOR_SIMULATION = ("documentation/", "sources/", "extra/")


def extracted(path: Path) -> Path:
    """The FMU extracted once per content and process, without what only people and
    build tools read (:data:`NOT_FOR_SIMULATION`).

    Every extraction to a new folder would load the FMU's library again from a new
    path, and pythonfmu libraries can never be unloaded: a thousand instances would
    map a thousand copies.  Folders are removed when the process exits.
    """
    import atexit
    import hashlib

    from .tempfolders import make_temp_folder

    with open(path, "rb") as stream:
        digest = hashlib.file_digest(stream, "sha256").hexdigest()
    folder, owner = _EXTRACTED.get(digest, (None, None))
    if folder is None or not folder.exists():
        if not _CLEANUP_REGISTERED.get(os.getpid()):
            # atexit for this process; multiprocessing's exit hook for its worker
            # processes, which end with os._exit and never run atexit.
            atexit.register(remove_extracted)
            from multiprocessing import util

            util.Finalize(None, remove_extracted, exitpriority=0)
            _CLEANUP_REGISTERED[os.getpid()] = True
        folder = make_temp_folder("orchestrator-fmu-")
        _EXTRACTED[digest] = (folder, os.getpid())  # registered first: removed at exit whatever happens next
        try:
            extract_checked(Path(path), folder, _simulation_members(Path(path)))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            del _EXTRACTED[digest]
            raise
    return folder


def _simulation_members(path: Path) -> list[str] | None:
    """The members of the FMU a simulation needs (None: a damaged archive, which
    :func:`extract_checked` then reports in its words).  Every name is checked, also
    of the members left out: an FMU with a name that leaves the archive is refused."""
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError):
        return None
    for name in names:
        check_member_name(name, path)
    return [name for name in names if not name.startswith(NOT_FOR_SIMULATION)]


def remove_extracted() -> None:
    """Remove every folder :func:`extracted` made in this process (at exit, or when no
    FMU is loaded); a forked child leaves its parent's folders alone.  A stop signal
    waits while it runs (at exit it would leave half a folder and a traceback), then
    takes effect: ignored, it would be lost."""
    from .stopping import signals_deferred

    with signals_deferred():
        for digest, (folder, owner) in list(_EXTRACTED.items()):
            if owner == os.getpid():
                shutil.rmtree(folder, ignore_errors=True)
            del _EXTRACTED[digest]
