"""An FMI 2.0 co-simulation FMU as a master slave, on fmpy.

Value references and buffers are resolved once in ``bind``; a step calls the raw
fmi2 functions with preallocated arrays (no per-step name look-ups, no lists).
"""

from __future__ import annotations

import ctypes
import logging
import math
import weakref
import zipfile
from collections import deque
from pathlib import Path
from typing import Sequence

import numpy as np

from .archives import MAX_XML_BYTES, check_member_name, extracted, read_member, remove_extracted
from .feedthrough import declares_feedthrough
from .literals import parse_integer, parse_real
from .protocol import MasterError, StepFailed, did_you_mean

__all__ = ["FmuError", "FmuRefused", "FmuSlave", "extracted", "parse_value", "read_fmu_description", "remove_extracted"]

LOG = logging.getLogger(__name__)

STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
FMI2_TYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "Enumeration": ctypes.c_int}
_SETTERS = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean", "Enumeration": "fmi2SetInteger"}
_GETTERS = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean", "Enumeration": "fmi2GetInteger"}
#: The FMI calls a step makes without fmpy's wrappers.
_RAW_CALLS = {*_SETTERS.values(), *_GETTERS.values(), "fmi2DoStep"}


class FmuError(MasterError):
    """A file that cannot serve as an FMI 2.0 co-simulation slave."""


class FmuRefused(MasterError):
    """An FMU refused a call outside the stepping loop: instantiation, setup, a value
    being set, initialization (e.g. a parameter out of range)."""


#: FMI 2.0 Integers are 32-bit C ints.
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1

def read_fmu_description(path: Path):
    """The model description of an FMI 2.0 or 3.0 co-simulation FMU, or a one-line FmuError."""
    from xml.etree import ElementTree

    from fmpy import read_model_description

    path = Path(path)
    if not path.exists():
        raise FmuError(f"{path}: no such file")
    if path.is_dir() or not zipfile.is_zipfile(path):
        raise FmuError(f"{path}: not an FMU (not a zip archive)")
    try:
        with zipfile.ZipFile(path) as archive:
            for name in archive.namelist():
                check_member_name(name, path)
            xml = read_member(archive, "modelDescription.xml", path, MAX_XML_BYTES)
    except KeyError:
        raise FmuError(f"{path}: not an FMU (no modelDescription.xml)") from None
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, ValueError, NotImplementedError) as error:
        raise FmuError(f"{path}: not an FMU (damaged archive: {error})") from None
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError as error:
        raise FmuError(f"{path}: modelDescription.xml is not XML ({error})") from None
    version = root.get("fmiVersion")
    if root.tag != "fmiModelDescription" or version is None:
        raise FmuError(f"{path}: modelDescription.xml is not an FMI model description")
    if version.startswith("3."):
        from .fmi3_refusals import fmi3_refusal  # FMI 3.0 FMUs run in orchestrator.fmu3_slave

        problem = fmi3_refusal(path, root)
        if problem:
            raise FmuError(problem)
    elif version != "2.0":
        raise FmuError(f"{path}: an FMI {version} FMU; only FMI 2.0 and 3.0 co-simulation FMUs are supported")
    elif root.find("CoSimulation") is None:
        raise FmuError(f"{path}: model exchange only; this master needs an FMI 2.0 co-simulation FMU")
    try:
        description = read_model_description(path, validate=False)
    except Exception as error:  # lxml and fmpy raise many kinds
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        what = f"an FMI {version} FMU with an unreadable" if version != "2.0" else "unreadable"
        raise FmuError(f"{path}: {what} modelDescription.xml ({first_line})") from None
    identifier = description.coSimulation.modelIdentifier or ""
    if not identifier or any(bad in identifier for bad in ("/", "\\", "..", ":", "\x00")):
        raise FmuError(f"{path}: modelIdentifier {identifier!r} is not a plain file name (it names the binary"
                       " inside the FMU)")
    return description


def parse_value(kind: str, value: object, where: str):
    """A start value from text or Python, checked against the variable type; numbers as
    :mod:`orchestrator.literals` reads them (an Integer is an integer literal or a Python
    integer: ``2.0`` and ``1e0`` are refused), an Integer must fit FMI's 32 bits, a value
    an SSP bound as another type is refused."""
    bound = getattr(value, "ssp_type", None)
    if bound is not None and bound != kind and {bound, kind} != {"Integer", "Enumeration"}:
        raise MasterError(f"{where}: the system file binds an ssv:{bound} value ({value!s}) to this {kind} variable")
    if kind == "Real":
        return parse_real(value, where)
    if kind == "Boolean":
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise MasterError(f"{where}: {value!r} is not a Boolean (use true or false)")
    if kind in ("Integer", "Enumeration"):
        number = parse_integer(value, where)
        if not INT32_MIN <= number <= INT32_MAX:
            raise MasterError(f"{where}: {value!r} is outside the 32-bit Integer range [{INT32_MIN}, {INT32_MAX}]")
        return number
    if kind == "String":
        return str(value)
    raise MasterError(f"{where}: variables of type {kind} are not supported")


def _pointer(array: np.ndarray):
    """A C double pointer into a contiguous float64 array (which must outlive its use)."""
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _forget_repeated_resource_paths() -> None:
    """pythonfmu puts the FMU's resources folder on sys.path at every instantiation;
    keep only the first occurrence so a thousand instances do not slow every import."""
    import sys

    seen = set()
    sys.path[:] = [p for p in sys.path if not (p in seen or seen.add(p))]


_LOG_ROUTES: dict[int, "weakref.ref[FmuSlave]"] = {}
_ROUTER = []


def _log_router():
    """One logger callback for all instances, routed by componentEnvironment.

    fmpy's printf proxy keeps a single global Python callback: per-instance
    callbacks would all end up in the last instance's log.
    """
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE

    if not _ROUTER:
        def route(env, instance, status, category, message):
            slave = _LOG_ROUTES.get(env)
            slave = slave() if slave is not None else None
            text = message.decode("utf-8", "replace") if message else ""
            if slave is not None:
                slave.log(status, text)
            else:  # an FMU loaded with fmpy's own default callbacks in this process
                label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"status {status}"
                print(f"[{label}] {text}")

        _ROUTER.append(fmi2CallbackLoggerTYPE(route))
    return _ROUTER[0]


class _Port:
    """One FMI type's share of a slave's outputs or inputs: VRs and a C buffer."""

    __slots__ = ("kind", "vrs", "buffer", "view", "count", "positions", "span", "function")

    def __init__(self, kind: str, vrs: list[int], positions: list[int], function) -> None:
        self.kind = kind
        self.count = len(vrs)
        self.vrs = (ctypes.c_uint * self.count)(*vrs)
        self.buffer = (FMI2_TYPES[kind] * self.count)()
        self.view = np.frombuffer(self.buffer, dtype=np.float64 if kind == "Real" else np.int32)
        self.positions = np.asarray(positions, dtype=np.intp)
        # Contiguous positions (the usual case) are copied as one slice.
        contiguous = self.count and positions == list(range(positions[0], positions[0] + self.count))
        self.span = slice(positions[0], positions[0] + self.count) if contiguous else self.positions
        self.function = function


#: What the FMU-state calls do, the keys of FmuSlave.STATE_CALLS.
STATE_OPERATIONS = ("get", "set", "free", "serialize", "deserialize")
#: The methods of the Python loop; a slave that has its own is not stepped in C.
_STEPPING_METHODS = ("write_inputs", "do_step", "read_outputs", "read_connected")


class FmuSlave:
    """One instance of an FMI 2.0 co-simulation FMU, extracted to a temporary folder."""

    #: The status names of this FMI version, by value (messages name them).
    STATUS_NAMES: tuple[str, ...] = STATUS_NAMES
    #: How the master names the status of a slave that failed fatally (protocol.Slave).
    fatal_status = STATUS_NAMES[4]
    #: The FMU-state calls of this FMI version by what the slave does (messages name
    #: them; fmpy's method is the name without "fmiN"); the FMI 3.0 slave has its own.
    STATE_CALLS: dict[str, str] = dict(zip(STATE_OPERATIONS, ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                                                              "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate")))

    def __init__(self, path: Path, name: str, logging_on: bool = True) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.path = Path(path)
        self.name = name
        self.description = read_fmu_description(self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.direct_feedthrough = declares_feedthrough(self.description)  # see orchestrator.feedthrough
        # Outputs grouped by type, Reals first (as fmpy's own result files have them);
        # String outputs have no place in a numeric result.
        order = {"Real": 0, "Integer": 1, "Enumeration": 1, "Boolean": 2}
        outputs = [v for v in self.description.modelVariables if v.causality == "output" and v.type in order]
        self.output_names = [v.name for v in sorted(outputs, key=lambda v: order[v.type])]
        self._start_log(logging_on)
        self._unzip_dir = extracted(self.path)
        self._check_binary()
        self._instantiated = False
        self._freed = False
        self._fatal = False
        try:
            self.fmu = FMU2Slave(
                guid=self.description.guid,
                unzipDirectory=self._unzip_dir,
                modelIdentifier=self.description.coSimulation.modelIdentifier,
                instanceName=name,
            )
        except Exception as error:
            raise FmuError(f"{self.path}: cannot load its binary for this platform ({error})") from None
        # fmpy types every FMI function on the FMU's ``dll`` (ctypes keeps one function object
        # per name): those raw calls, without fmpy's checking wrapper, step the FMU.
        self._functions = {name: getattr(self.fmu.dll, name) for name in _RAW_CALLS}
        self._component = None

    def _start_log(self, logging_on: bool) -> None:
        """The FMU's messages: the last 50 kept for error reports (either FMI version)."""
        self.messages: deque[tuple[int, str]] = deque(maxlen=50)
        self._message_count = 0  # messages kept so far: those of one call are the last few
        self._logging_on = logging_on

    def _check_binary(self) -> None:
        """A damaged or foreign binary is refused before fmpy loads it (see orchestrator.binaries)."""
        from fmpy import platform, sharedLibraryExtension

        from .binaries import check_shared_library

        identifier = self.description.coSimulation.modelIdentifier
        binary = Path(self._unzip_dir) / "binaries" / platform / f"{identifier}{sharedLibraryExtension}"
        check_shared_library(binary, f"{self.path}: binaries/{platform}/{binary.name}")

    # -- variables ---------------------------------------------------------------------
    def _variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            hint = did_you_mean(name, list(self.variables))
            raise MasterError(f"{self.name}.{name}: no such variable in {self.path.name}{hint}") from None

    def variable_type(self, name: str) -> str:
        return self._variable(name).type

    def causality(self, name: str) -> str:
        return self._variable(name).causality

    def bind(
        self, outputs: np.ndarray, input_names: Sequence[str], inputs: np.ndarray | None = None, needed=()
    ) -> None:
        """Resolve value references once; outputs is this slave's slice of the master's
        array, ``inputs`` (optional) the view its inputs are sent from, ``needed`` the
        positions of the outputs that feed a connection."""
        self.outputs = outputs
        self.inputs = inputs if inputs is not None else np.zeros(len(input_names))
        self._output_ports = self._ports(self.output_names, _GETTERS)
        self._input_ports = self._ports(list(input_names), _SETTERS)
        # Real outputs are one contiguous run at the front: read them in place.
        real = [p for p in self._output_ports if p.kind == "Real"]
        self._real_out = real[0] if real else None
        if self._real_out is not None:
            self._real_out_pointer = _pointer(outputs[: self._real_out.count])
        self._other_out = [p for p in self._output_ports if p.kind != "Real"]
        self._connected = self._connected_reader(list(needed))
        real_in = [p for p in self._input_ports if p.kind == "Real"]
        self._real_in = real_in[0] if real_in else None
        self._other_in = [p for p in self._input_ports if p.kind != "Real"]
        if self._real_in is not None:
            # All-Real inputs (the usual case) are sent straight from ``inputs``.
            direct = not self._other_in
            self._real_in_values = self.inputs if direct else np.zeros(self._real_in.count)
            self._real_in_direct = direct
            self._real_in_pointer = _pointer(self._real_in_values)

    def _connected_reader(self, needed: list[int]):
        """(real call arguments or None, other ports) for read_connected: one
        fmi2GetReal over the run of Real outputs that covers the needed ones."""
        real = self._real_out
        real_needed = [i for i in needed if real is not None and i < real.count]
        call = None
        self._connected_first = 0
        if real_needed:
            first, last = real_needed[0], real_needed[-1] + 1
            vrs = (ctypes.c_uint * (last - first))(*real.vrs[first:last])
            call = (real.function, vrs, last - first, _pointer(self.outputs[first:last]))
            self._connected_first = first
        others = [p for p in self._other_out if any(i in p.positions for i in needed)]
        return call, others

    def stepping_calls(self, connected_only: bool = False):
        """The FMI calls of a step for the C kernel (orchestrator.stepper), in the order
        write_inputs, do_step and read_outputs (read_connected if ``connected_only``) make them:
        ``(component, fmi2DoStep, sets, gets)``, each set or get ``(name, type,
        function, vrs, positions)`` with positions in ``input_names`` (sets) or
        ``output_names`` (gets); the name is the one a failure reports.

        None (step me in Python) before instantiation, after fmi2Fatal, and for a
        subclass or instance that overrides one of the stepping methods."""
        if self._component is None or self._fatal or self._freed:
            return None
        for name in _STEPPING_METHODS:
            if getattr(type(self), name) is not getattr(FmuSlave, name) or name in vars(self):
                return None

        def entry(port, real_name):
            name = real_name if port.kind == "Real" else port.function.__name__
            return name, port.kind, port.function, port.vrs, port.positions.tolist()

        sets = [entry(port, "fmi2SetReal") for port in (self._real_in, *self._other_in) if port is not None]
        if not connected_only:
            gets = [entry(port, "fmi2GetReal") for port in (self._real_out, *self._other_out) if port is not None]
        else:
            call, others = self._connected
            gets = []
            if call is not None:
                function, vrs, count, _ = call
                first = self._connected_first
                gets.append(("fmi2GetReal", "Real", function, vrs, list(range(first, first + count))))
            gets += [entry(port, "fmi2GetReal") for port in others]
        return self._component, self._do_step, sets, gets

    def read_connected(self) -> None:
        """Only the outputs that feed a connection (the master's connected-only loop)."""
        if self._fatal or self._freed:
            self._require_usable("fmi2GetReal")
        call, others = self._connected
        if call is not None:
            function, vrs, count, pointer = call
            status = function(self._component, vrs, count, pointer)
            if status > 1:
                self.fail("fmi2GetReal", status)
        self._read_ports(others)

    def _read_ports(self, ports) -> None:
        """Integer/Boolean outputs: into their C buffers, then as doubles into ``outputs``."""
        for port in ports:
            status = port.function(self._component, port.vrs, port.count, port.buffer)
            if status > 1:
                self.fail(port.function.__name__, status)
            self.outputs[port.span] = port.view

    def _ports(self, names: list[str], functions: dict[str, str]) -> list[_Port]:
        by_kind: dict[str, tuple[list[int], list[int]]] = {}
        for position, name in enumerate(names):
            variable = self._variable(name)
            if variable.type not in FMI2_TYPES:
                raise MasterError(f"{self.name}.{name}: type {variable.type} cannot be exchanged")
            vrs, positions = by_kind.setdefault(variable.type, ([], []))
            vrs.append(variable.valueReference)
            positions.append(position)
        return [_Port(kind, vrs, pos, self._functions[functions[kind]]) for kind, (vrs, pos) in by_kind.items()]

    # -- life cycle ----------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _log_router()
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        callbacks.componentEnvironment = id(self)
        _LOG_ROUTES[id(self)] = weakref.ref(self)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # without the proxy, printf-style arguments stay unexpanded
            pass
        self._callbacks = callbacks
        self._call("fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=self._logging_on))
        self._instantiated = True
        _forget_repeated_resource_paths()
        self._component = self.fmu.component
        self._do_step = self._functions["fmi2DoStep"]
        self._call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))

    def log(self, status: int, text: str) -> None:
        """A message from the FMU: kept for error reports; warnings go to Python logging."""
        if status > 0 or LOG.isEnabledFor(logging.DEBUG):
            text = text.removeprefix(f"{self.name}: ")
            self.messages.append((status, text))
            self._message_count += 1
            level = logging.WARNING if status in (1, 2) else logging.INFO if status > 2 else logging.DEBUG
            LOG.log(level, "%s: %s", self.name, text)

    def _call(self, what: str, action) -> None:
        """Run a setup-time FMI call; a failure names the call, the status and the FMU's message."""
        from fmpy.fmi1 import FMICallException

        self._require_usable(what)
        before = self._message_count
        try:
            action()
        except FMICallException as error:
            self._fatal = self._fatal or error.status >= 4
            names = self.STATUS_NAMES
            status = names[error.status] if 0 <= error.status < len(names) else str(error.status)
            raise FmuRefused(f"{self.name}: {what} returned {status}: {self._last_message(before)}") from None
        except Exception as error:  # fmpy's own words ("Failed to instantiate model"): the FMU's reason first
            reason = self._last_message(before, default="")
            raise FmuRefused(f"{self.name}: {what} failed: {reason or error}") from None

    def _last_message(self, since: int | None = None, default: str = "no message from the FMU") -> str:
        """The FMU's most telling recent message (pythonfmu's own 'Fatal py exception'
        boilerplate only when there is nothing else), without a repeated instance name;
        with ``since`` (a message count) only what the FMU sent after it: a call's own."""
        messages = list(self.messages)
        if since is not None:
            messages = messages[len(messages) - min(len(messages), self._message_count - since):]
        relevant = [text for status, text in messages if status > 0]
        telling = [text for text in relevant if not text.startswith("Fatal py exception encountered")]
        chosen = (telling or relevant or [default])[-1]
        chosen = chosen.removeprefix(f"{self.name}: ").strip()
        return " ".join(chosen.split())

    def set_start_values(self, values: dict[str, object]) -> None:
        """Start values and parameters, before initialization (the master's setup)."""
        self.set_values(values)

    def set_values(self, values: dict[str, object]) -> None:
        """Set variables by name, e.g. a tunable parameter during the run."""
        for name, value in values.items():
            variable = self._variable(name)
            if variable.causality not in ("parameter", "input") and variable.initial not in ("exact", "approx"):
                raise MasterError(
                    f"{self.name}.{name}: causality {variable.causality} cannot be set (only parameters, inputs"
                    " and variables with a start value)"
                )
            parsed = parse_value(variable.type, value, f"{self.name}.{name}")
            vr = [variable.valueReference]
            setter = {
                "Real": self.fmu.setReal,
                "Integer": self.fmu.setInteger,
                "Enumeration": self.fmu.setInteger,
                "Boolean": self.fmu.setBoolean,
                "String": self.fmu.setString,
            }[variable.type]
            self._call(f"setting {name} = {value!r}", lambda setter=setter, vr=vr, parsed=parsed: setter(vr, [parsed]))

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    # -- the hot path ------------------------------------------------------------------------
    def read_outputs(self) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi2GetReal")
        real = self._real_out
        if real is not None:
            status = real.function(self._component, real.vrs, real.count, self._real_out_pointer)
            if status > 1:
                self.fail("fmi2GetReal", status)
        self._read_ports(self._other_out)

    def write_inputs(self) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi2SetReal")
        inputs = self.inputs
        real = self._real_in
        if real is not None:
            if not self._real_in_direct:
                self._real_in_values[:] = inputs[real.positions]
            status = real.function(self._component, real.vrs, real.count, self._real_in_pointer)
            if status > 1:
                self.fail("fmi2SetReal", status)
        for port in self._other_in:
            np.rint(inputs[port.span], out=port.view, casting="unsafe")
            status = port.function(self._component, port.vrs, port.count, port.buffer)
            if status > 1:
                self.fail(port.function.__name__, status)

    def do_step(self, time: float, step_size: float) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi2DoStep")
        status = self._do_step(self._component, time, step_size, 1)
        if status > 1:
            self.fail("fmi2DoStep", status, time)

    @property
    def fatal(self) -> bool:
        """True once the FMU returned fmi2Fatal: FMI 2.0 allows no further call."""
        return self._fatal

    def _require_usable(self, what: str) -> None:
        """Refuse a call to an instance that is freed or failed with fmi2Fatal: the FMU
        would crash the host (pythonfmu frees its objects after a fatal error)."""
        if self._fatal:
            raise StepFailed(self.name, math.nan, "fmi2Fatal",
                             f"{what}: the instance failed with fmi2Fatal earlier and may not be called again")
        if self._freed:
            raise MasterError(f"{self.name}: {what}: the instance was freed (its open_execution block ended)")

    def fail(self, what: str, status: int, time: float = math.nan) -> None:
        """Raise the StepFailed for a call that returned ``status`` (after fmi2Fatal the
        instance is never called again)."""
        self._fatal = self._fatal or status >= 4
        name = self.STATUS_NAMES[status] if 0 <= status < len(self.STATUS_NAMES) else f"status {status}"
        raise StepFailed(self.name, time, name, f"{what}: {self._last_message()}")

    # -- FMU state --------------------------------------------------------------------------
    def _state_call(self, operation: str, *arguments):
        """One FMU-state call of STATE_CALLS; a failure names the call."""
        call = self.STATE_CALLS[operation]
        try:
            return getattr(self.fmu, call[4].lower() + call[5:])(*arguments)
        except Exception as error:
            raise StepFailed(self.name, math.nan, "failure", f"{call}: {error}") from None

    def get_state(self):
        """An FMU state handle (fmi2GetFMUstate); free it with free_state."""
        self._require_usable(self.STATE_CALLS["get"])
        self._require_state_support()
        return self._state_call("get")

    def set_state(self, state) -> None:
        self._require_usable(self.STATE_CALLS["set"])
        self._require_state_support()
        self._state_call("set", state)

    def free_state(self, state) -> None:
        """Free a state handle; nothing for an instance that failed fatally or was freed
        (no call is allowed then; the memory is lost with the instance)."""
        if self._fatal or self._freed:
            return
        try:
            self._state_call("free", state)
        except StepFailed:
            pass

    def serialize_state(self, state) -> bytes:
        self._require_usable(self.STATE_CALLS["serialize"])
        self._require_serialization()
        return bytes(self._state_call("serialize", state))

    def deserialize_state(self, data: bytes):
        """An FMU state handle from serialize_state's bytes (free it with free_state)."""
        self._require_usable(self.STATE_CALLS["deserialize"])
        self._require_serialization()
        return self._state_call("deserialize", data)

    def _require_serialization(self) -> None:
        if not self.description.coSimulation.canSerializeFMUstate:
            raise MasterError(f"{self.name}: {self.path.name} cannot serialize its FMU state")

    def _require_state_support(self) -> None:
        if not self.description.coSimulation.canGetAndSetFMUstate:
            raise MasterError(f"{self.name}: {self.path.name} cannot get and set its FMU state")

    # -- the end ------------------------------------------------------------------------------
    def terminate(self) -> None:
        self._require_usable("fmi2Terminate")
        if self._instantiated:
            try:
                self.fmu.terminate()
            except Exception:  # a failed FMU may refuse; freeing still follows
                pass

    def free(self) -> None:
        """Free the instance and unload the library (the extracted folder stays for
        other instances of the same FMU until the process exits)."""
        if self._freed:
            return
        self._freed = True
        _LOG_ROUTES.pop(id(self), None)
        if self._fatal:
            # FMI 2.0: after fmi2Fatal no further call is allowed, and pythonfmu
            # 0.7 indeed double-frees its Python objects on fmi2FreeInstance then.
            # The instance is left as it is (its memory is lost, the process is safe).
            return
        try:
            if self._instantiated:
                self.fmu.freeInstance()
            elif hasattr(self, "fmu"):
                self.fmu.freeLibrary()
        except Exception:
            pass
