"""The optional C stepping kernel: many communication steps of FmuSlaves per call.

The FMI calls of a step cost about 1 µs each through ctypes; ``_stepper.c`` makes
them from C, a chunk of steps at a time, with exactly the Python loop's semantics
(``Execution.run_until`` is the reference and the fallback).  Here:

* :func:`library` compiles ``_stepper.c`` once per source and compiler into
  ``$XDG_CACHE_HOME/orchestrator/`` (default ``~/.cache/orchestrator/``), atomically,
  and loads it.  Without a C compiler it is None and one debug log line (the Python
  loop is the documented fallback); with a compiler, a failure to build or load it
  (a compile error, no writable cache) is None too, but one warning that names the
  compiler's error, since the run is then several times slower;
  :func:`kernel_problem` says why it is None;
* :func:`kernel_for` gives a :class:`Kernel` for an Execution's slaves when every
  one offers its raw FMI calls through ``stepping_calls`` (the optional part of
  :class:`~orchestrator.protocol.Slave`; a slave that answers None keeps the Python
  loop) and the library is there; ``ORCHESTRATOR_PURE_PYTHON=1`` forces the Python loop.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shlex
import subprocess
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from .binaries import check_shared_library
from .compilers import HOST_PLATFORM, CompilerNotFound, compiler_errors, find_compiler, shared_library_command
from .environment import pure_python_requested, user_cache_root

__all__ = ["CHUNK", "Kernel", "cache_folder", "kernel_for", "kernel_problem", "library"]

LOG = logging.getLogger(__name__)
SOURCE = Path(__file__).with_name("_stepper.c")
CHUNK = 1000  # the most steps per kernel call (rows buffer size)


# -- the C structures (orchestrator/_stepper.c) -------------------------------------------
class _Call(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("kind", ctypes.c_int), ("count", ctypes.c_size_t),
                ("vrs", ctypes.c_void_p), ("index", ctypes.c_void_p), ("buffer", ctypes.c_void_p)]


class _Slave(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("n_sets", ctypes.c_size_t),
                ("n_gets", ctypes.c_size_t), ("sets", ctypes.POINTER(_Call)), ("gets", ctypes.POINTER(_Call)),
                ("fmi3", ctypes.c_int)]


class _System(ctypes.Structure):
    _fields_ = [("n_slaves", ctypes.c_size_t), ("slaves", ctypes.POINTER(_Slave)), ("jacobi", ctypes.c_int),
                ("t0", ctypes.c_double), ("h", ctypes.c_double), ("values", ctypes.c_void_p),
                ("n_values", ctypes.c_size_t), ("n_feedthrough", ctypes.c_size_t),
                ("feedthrough", ctypes.c_void_p)]


class _Failure(ctypes.Structure):
    _fields_ = [("slave", ctypes.c_int), ("call", ctypes.c_int), ("status", ctypes.c_int)]


#: Call.kind in _stepper.c per (abi, exchanged type): the C type of the values.
_KIND_INT, _KIND_REAL, _KIND_BOOL = 0, 1, 2
_KINDS = {"Real": _KIND_REAL, "Integer": _KIND_INT, "Enumeration": _KIND_INT, "Boolean": _KIND_INT,
          "Float64": _KIND_REAL, "Int32": _KIND_INT}
_FMI3_KINDS = {**_KINDS, "Boolean": _KIND_BOOL}  # fmi3Boolean is a C bool
#: Failure.call for fmi3DoStep's outcomes (see _stepper.c)
_DO_STEP, _TERMINATE, _EVENT, _EARLY = -1, -2, -3, -4


# -- building and loading ---------------------------------------------------------------------
def cache_folder() -> Path:
    """Where the compiled kernel is kept, per user."""
    return user_cache_root() / "orchestrator"


class CompilerMissing(FileNotFoundError):
    """No C compiler: the Python loop is the documented fallback, not a fault."""


def library():
    """The compiled kernel (a ctypes.CDLL), or None (then :func:`kernel_problem` says why)."""
    return _load(os.environ.get("CC") or "cc", str(cache_folder()))[0]


def kernel_problem() -> str | None:
    """Why :func:`library` is None (no compiler, the compiler's error, a load error), else None."""
    return _load(os.environ.get("CC") or "cc", str(cache_folder()))[1]


@functools.lru_cache(maxsize=None)
def _load(compiler: str, folder: str):
    """(library, None) or (None, why); cached, so each problem is reported once."""
    try:
        path = _build(shlex.split(compiler), Path(folder))
        check_shared_library(path, f"C stepping kernel {path}")
        lib = ctypes.CDLL(str(path))
        run = lib.cosim_run_steps
    except CompilerMissing as error:
        LOG.debug("C stepping kernel unavailable, using the Python loop: %s", error)
        return None, str(error)
    except Exception as error:  # a compiler is there, so this is a fault: say so
        LOG.warning("the C stepping kernel failed to build or load, using the slower Python loop: %s", error)
        return None, str(error)
    run.argtypes = [ctypes.POINTER(_System), ctypes.c_longlong, ctypes.c_longlong, ctypes.c_void_p,
                    ctypes.POINTER(_Failure)]
    run.restype = ctypes.c_longlong
    return lib, None


def _build(command: list[str], folder: Path) -> Path:
    """The shared library in the cache, compiled first if this source and compiler have
    none yet (to a temporary file, then renamed: a reader never sees half a file)."""
    import fmpy

    try:
        compiler, *arguments = find_compiler(HOST_PLATFORM, shlex.join(command), "the C stepping kernel")
    except CompilerNotFound as error:
        raise CompilerMissing(str(error)) from None
    include = Path(fmpy.__file__).resolve().parent / "c-code"
    stat = os.stat(compiler)
    digest = hashlib.sha256()
    headers = ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
    for part in (SOURCE.read_bytes(), *((include / header).read_bytes() for header in headers), os.path.realpath(compiler),
                 f"{stat.st_size} {stat.st_mtime_ns}",
                 shlex.join(shared_library_command(HOST_PLATFORM, arguments, [SOURCE], Path("out")))):
        digest.update(part if isinstance(part, bytes) else part.encode())
    target = folder / f"stepper-{digest.hexdigest()[:20]}.so"
    if _intact(target):
        return target
    folder.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=".stepper-", suffix=".so", dir=folder)
    os.close(handle)
    try:
        call = shared_library_command(HOST_PLATFORM, [compiler, *arguments], [SOURCE], Path(temporary), [include])
        result = subprocess.run(call, capture_output=True, text=True, timeout=120)
        if result.returncode != 0:
            raise RuntimeError(f"{shlex.join(command)} failed on {SOURCE.name}: {compiler_errors(result.stderr)}")
        _record_hash(Path(temporary), _hash_file(target))
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return target


def _hash_file(library: Path) -> Path:
    """Where the SHA-256 of a cached library is recorded when it is built."""
    return library.with_name(library.name + ".sha256")


def _record_hash(built: Path, record: Path) -> None:
    handle, temporary = tempfile.mkstemp(prefix=".stepper-", suffix=".sha256", dir=record.parent)
    with os.fdopen(handle, "w") as stream:
        stream.write(hashlib.sha256(built.read_bytes()).hexdigest() + "\n")
    os.replace(temporary, record)


def _intact(library: Path) -> bool:
    """True if the cached library is there and its bytes have the hash recorded at its
    build.  A damaged one (truncated by a full disk, overwritten) would kill the process
    with SIGBUS when loaded: it is removed and rebuilt instead."""
    record = _hash_file(library)
    try:
        expected = record.read_text().strip()
        actual = hashlib.sha256(library.read_bytes()).hexdigest()
    except OSError:
        actual, expected = "", "missing"
    if actual == expected:
        return True
    if library.exists() or record.exists():
        level = logging.WARNING if record.exists() else logging.DEBUG  # no record: a cache of an older version
        LOG.log(level, "the cached C stepping kernel %s is damaged or unverified; rebuilding it", library)
        for path in (library, record):
            try:
                path.unlink()
            except OSError:
                pass
    return False


# -- the kernel ------------------------------------------------------------------------------------
def kernel_for(slaves: Sequence, wiring: Sequence, values: np.ndarray, jacobi: bool, start_time: float,
               step_size: float, connected_only: bool, feedthrough: Sequence[int] = ()) -> "Kernel | None":
    """A Kernel for these slaves, or None: then the Python loop runs.  ``wiring`` has
    per slave (offset of its outputs in ``values``, value index of each input);
    ``feedthrough`` the slaves whose inputs are set and outputs read again after a
    Jacobi step (Execution.feedthrough)."""
    if pure_python_requested():
        return None
    calls = []
    for slave in slaves:
        offer = getattr(slave, "stepping_calls", None)
        found = offer(connected_only) if offer is not None else None
        if found is None:
            return None  # this slave steps through its Python methods
        calls.append(found)
    lib = library()
    if lib is None:
        return None
    return Kernel(lib, slaves, calls, wiring, values, jacobi, start_time, step_size, connected_only, feedthrough)


class Kernel:
    """The C tables for one Execution: per slave its set and get calls with value
    references, index arrays and buffers.  ``rows`` (CHUNK x values) receives the
    values after each step unless ``connected_only``."""

    def __init__(self, lib, slaves, calls, wiring, values, jacobi, start_time, step_size, connected_only,
                 feedthrough: Sequence[int] = ()) -> None:
        self.slaves = list(slaves)
        self.rows = None if connected_only else np.empty((CHUNK, values.size))
        self.max_chunk = CHUNK
        self._values = values
        self._keep: list = []  # everything the C tables point to
        self._names: list[list[str]] = []  # per slave: the call names, sets then gets
        self._abis: list[str] = []
        table = (_Slave * len(self.slaves))()
        for entry, offer, (offset, sources) in zip(table, calls, wiring):
            component, do_step, sets, gets = offer[:4]
            abi = offer[4] if len(offer) > 4 else "fmi2"
            if abi not in ("fmi2", "fmi3"):
                raise ValueError(f"stepping_calls: unknown calling convention {abi!r}")
            kinds = _FMI3_KINDS if abi == "fmi3" else _KINDS
            self._abis.append(abi)
            sources = np.asarray(sources, dtype=np.intp)
            calls = [self._call(c, sources[c[4]], kinds) for c in sets]
            calls += [self._call(c, offset + np.asarray(c[4], dtype=np.intp), kinds) for c in gets]
            array = (_Call * max(len(calls), 1))(*calls)
            self._keep.append(array)
            entry.component, entry.do_step = component, ctypes.cast(do_step, ctypes.c_void_p).value
            entry.n_sets, entry.n_gets = len(sets), len(gets)
            entry.fmi3 = int(abi == "fmi3")
            entry.sets = ctypes.cast(array, ctypes.POINTER(_Call))
            entry.gets = ctypes.cast(ctypes.addressof(array) + len(sets) * ctypes.sizeof(_Call), ctypes.POINTER(_Call))
            self._names.append([c[0] for c in sets] + [c[0] for c in gets])
        self._table = table
        self._feedthrough = np.asarray(feedthrough if jacobi else (), dtype=np.intc)
        self._system = _System(len(self.slaves), table, int(jacobi), start_time, step_size,
                               values.ctypes.data, values.size, self._feedthrough.size,
                               self._feedthrough.ctypes.data if self._feedthrough.size else None)
        self._failure = _Failure()
        self._rows_pointer = None if self.rows is None else self.rows.ctypes.data
        self._run = lib.cosim_run_steps

    def _call(self, call, where: np.ndarray, kinds: dict[str, int]) -> _Call:
        """One set/get call; Reals that are one run of ``values`` go to/from there directly."""
        name, kind, function, vrs, _ = call
        code = kinds[kind]
        real = code == _KIND_REAL
        entry = _Call(ctypes.cast(function, ctypes.c_void_p).value, code, len(where), ctypes.addressof(vrs))
        self._keep.append(vrs)
        if real and where.size and np.array_equal(where, np.arange(where[0], where[0] + where.size)):
            entry.index, entry.buffer = None, self._values[where[0]:].ctypes.data
        else:
            index = np.ascontiguousarray(where, dtype=np.intp)
            buffer = np.zeros(where.size, dtype={_KIND_REAL: np.float64, _KIND_INT: np.int32, _KIND_BOOL: np.bool_}[code])
            self._keep += [index, buffer]
            entry.index, entry.buffer = index.ctypes.data, buffer.ctypes.data
        return entry

    def run(self, first: int, count: int):
        """Steps first .. first + count - 1: (steps finished, failure or None), where a
        failure is (slave index, call index: -1 = the step, -2..-4 fmi3DoStep's
        terminateSimulation, eventHandlingNeeded, earlyReturn, status)."""
        done = self._run(ctypes.byref(self._system), first, count, self._rows_pointer, ctypes.byref(self._failure))
        failure = self._failure
        if failure.slave < 0:
            return done, None
        return done, (failure.slave, failure.call, failure.status)

    def raise_failure(self, failure, time: float) -> None:
        """Raise the StepFailed (or SimulationTerminated) the Python loop raises for the
        same call; ``time`` is where the steps made stopped."""
        index, call, status = failure
        slave = self.slaves[index]
        if call == _DO_STEP:
            slave.fail(f"{self._abis[index]}DoStep", status, time)
        elif call in (_TERMINATE, _EVENT, _EARLY):
            # a terminating step was finished (time is its end); the others were not
            start = time - self._system.h if call == _TERMINATE else time
            slave.step_flagged(call == _EVENT, call == _TERMINATE, call == _EARLY, start, self._system.h)
        else:
            slave.fail(self._names[index][call], status)
