"""An FMI 3.0 co-simulation FMU as a master slave, on fmpy.fmi3.FMU3Slave.

The master sees the same :class:`~orchestrator.protocol.Slave` as for FMI 2.0: its
exchange types are the FMI 2.0 names (``Float64`` is ``Real``, ``Int32`` is
``Integer``, ``Boolean`` is ``Boolean``), so connections across versions type-check
and results look the same; ``declared_type`` gives the FMI 3.0 name for messages.
The instance runs without event mode and without early return; an FMU that needs
clocks or Scheduled Execution, or has no CoSimulation interface, is refused when its
model description is read.  A step whose ``terminateSimulation`` comes back true ends
the run (:class:`~orchestrator.protocol.SimulationTerminated`); ``eventHandlingNeeded``
or an early return is a failed step.
"""

from __future__ import annotations

import ctypes
import weakref
from pathlib import Path

import numpy as np

from .feedthrough import declares_feedthrough
from .fmu_slave import STATE_OPERATIONS, FmuError, FmuSlave, extracted, parse_value, read_fmu_description
from .protocol import MasterError, SimulationTerminated, StepFailed

__all__ = ["Fmu3Slave", "exchange_type", "is_fmi3"]

STATUS_NAMES = ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")
#: FMI 3.0 type -> (the master's exchange type, C type of the buffer)
EXCHANGED = {"Float64": ("Real", ctypes.c_double), "Int32": ("Integer", ctypes.c_int32),
             "Boolean": ("Boolean", ctypes.c_bool)}
_INTEGER_RANGES = {f"{s}Int{b}": ((-(2 ** (b - 1)), 2 ** (b - 1) - 1) if s == "" else (0, 2**b - 1))
                   for s in ("", "U") for b in (8, 16, 32, 64)}
_GETTERS = {"Real": "fmi3GetFloat64", "Integer": "fmi3GetInt32", "Boolean": "fmi3GetBoolean"}
_SETTERS = {"Real": "fmi3SetFloat64", "Integer": "fmi3SetInt32", "Boolean": "fmi3SetBoolean"}


#: FMI 3.0 types whose values FMI 2.0's kinds hold (for parsing values of either version).
_AS_FMI2 = {"Float64": "Real", "Float32": "Real", "Int32": "Integer", "Int16": "Integer", "Int8": "Integer",
            "UInt16": "Integer", "UInt8": "Integer"}


def exchange_type(declared: str) -> str:
    """FMI 2.0's name of a type of either version (Float64 -> Real, Int32 -> Integer, ...);
    a type without one (Int64, Binary, Clock) stays as it is."""
    return _AS_FMI2.get(declared, declared)


def is_fmi3(path: Path) -> bool:
    """True if the file's model description says FMI 3.x (only its root element is
    looked at; whether the FMU is usable is for the slave's own checks to say)."""
    import io
    import zipfile
    from xml.etree import ElementTree

    from .archives import MAX_XML_BYTES, read_member

    try:
        with zipfile.ZipFile(path) as archive:
            xml = read_member(archive, "modelDescription.xml", Path(path), MAX_XML_BYTES)
        for _, element in ElementTree.iterparse(io.BytesIO(xml), events=("start",)):
            return (element.get("fmiVersion") or "").startswith("3.")
    except Exception:  # not an FMU at all: FmuSlave says so in its own words
        return False
    return False


#: The functions a co-simulation run calls: an FMU must export these.  fmpy binds every
#: fmi3 function; a binary without, say, the model exchange ones (which a co-simulation
#: FMU need not have) gets stand-ins that return fmi3Error, never reached here.
REQUIRED_FUNCTIONS = frozenset(
    ["fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode", "fmi3ExitInitializationMode",
     "fmi3Terminate", "fmi3DoStep", "fmi3GetVersion"]
    + [f"fmi3{verb}{kind}" for verb in ("Get", "Set") for kind in ("Float64", "Int32", "Boolean")])
_TOLERANT: list = []


def _tolerant_fmu3_class():
    """fmpy's FMU3Slave, loading a binary that lacks functions outside REQUIRED_FUNCTIONS."""
    if _TOLERANT:
        return _TOLERANT[0]
    from fmpy.fmi3 import FMU3Slave

    stand_in = ctypes.CFUNCTYPE(ctypes.c_int)

    class TolerantFMU3Slave(FMU3Slave):  # not "FMU2...": fmpy picks the fmi3 prefix by the class name
        def _loadFunctions(self) -> None:
            library, missing = self.dll, []

            class Exports:
                def __getattr__(self, name: str):
                    try:
                        return getattr(library, name)
                    except AttributeError:
                        if name in REQUIRED_FUNCTIONS:
                            raise
                        missing.append(name)
                        return stand_in(lambda: 3)  # fmi3Error, if ever called

            self.dll = Exports()
            try:
                super()._loadFunctions()
            finally:
                self.dll = library
            self.missing_functions = missing

    _TOLERANT.append(TolerantFMU3Slave)
    return TolerantFMU3Slave


_LOG_ROUTES: dict[int, "weakref.ref[Fmu3Slave]"] = {}
_ROUTER: list = []


def _log_router():
    """One fmi3LogMessageCallback for all instances, routed by instanceEnvironment
    (as fmu_slave's FMI 2.0 router is by componentEnvironment)."""
    from fmpy.fmi3 import fmi3LogMessageCallback

    if not _ROUTER:
        def route(environment, status, category, message):
            slave = _LOG_ROUTES.get(environment or 0)
            slave = slave() if slave is not None else None
            text = message.decode("utf-8", "replace") if message else ""
            if slave is not None:
                slave.log(status, text)
            else:
                label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"status {status}"
                print(f"[{label}] {text}")

        _ROUTER.append(fmi3LogMessageCallback(route))
    return _ROUTER[0]


class _Port:
    """One exchange type's share of a slave's outputs or inputs: VRs and a C buffer."""

    __slots__ = ("kind", "declared", "vrs", "buffer", "view", "count", "positions", "span", "function")

    def __init__(self, declared: str, vrs: list[int], positions: list[int], function) -> None:
        self.kind, ctype = EXCHANGED[declared]
        self.declared = declared
        self.count = len(vrs)
        self.vrs = (ctypes.c_uint * self.count)(*vrs)
        self.buffer = (ctype * self.count)()
        self.view = np.frombuffer(self.buffer, dtype={"Real": np.float64, "Integer": np.int32,
                                                      "Boolean": np.bool_}[self.kind])
        self.positions = np.asarray(positions, dtype=np.intp)
        contiguous = self.count and positions == list(range(positions[0], positions[0] + self.count))
        self.span = slice(positions[0], positions[0] + self.count) if contiguous else self.positions
        self.function = function


_STEPPING_METHODS = ("write_inputs", "do_step", "read_outputs", "read_connected")


class Fmu3Slave(FmuSlave):
    """One instance of an FMI 3.0 co-simulation FMU (the FMI 2.0 slave's life cycle,
    checks and messages, with FMI 3.0's calls)."""

    STATUS_NAMES = STATUS_NAMES
    fatal_status = STATUS_NAMES[4]
    STATE_CALLS = dict(zip(STATE_OPERATIONS, ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState",
                                              "fmi3SerializeFMUState", "fmi3DeserializeFMUState")))

    def __init__(self, path: Path, name: str, logging_on: bool = True) -> None:
        FMU3Slave = _tolerant_fmu3_class()

        self.path = Path(path)
        self.name = name
        self.description = read_fmu_description(self.path)
        if not self.description.fmiVersion.startswith("3."):
            raise FmuError(f"{self.path}: an FMI {self.description.fmiVersion} FMU, not FMI 3.0")
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.direct_feedthrough = declares_feedthrough(self.description)  # see orchestrator.feedthrough
        order = {"Float64": 0, "Int32": 1, "Boolean": 2}
        outputs = [v for v in self.description.modelVariables
                   if v.causality == "output" and v.type in order and not v.dimensions]
        self.output_names = [v.name for v in sorted(outputs, key=lambda v: order[v.type])]
        self._start_log(logging_on)
        self._unzip_dir = extracted(self.path)
        self._check_binary()
        self._instantiated = False
        self._freed = False
        self._fatal = False
        self._stepping = self._terminated = False  # for fmi3Terminate before fmi3FreeInstance
        try:
            self.fmu = FMU3Slave(guid=self.description.guid, unzipDirectory=self._unzip_dir,
                                 modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        except Exception as error:
            raise FmuError(f"{self.path}: cannot load its binary for this platform ({error})") from None
        self._functions = self.fmu._functions
        self._component = None
        # fmi3DoStep's three flags (eventHandlingNeeded, terminateSimulation, earlyReturn)
        # in one 32-bit word: one look tells whether any is set.
        self._flags = ctypes.c_uint32(0)
        address = ctypes.addressof(self._flags)
        self._flag_pointers = tuple(ctypes.cast(address + i, ctypes.POINTER(ctypes.c_bool)) for i in range(3))
        self._last_time = ctypes.c_double(0.0)
        self._last_pointer = ctypes.byref(self._last_time)

    def _check_binary(self) -> None:
        from fmpy import platform_tuple, sharedLibraryExtension

        from .binaries import check_shared_library

        identifier = self.description.coSimulation.modelIdentifier
        binary = Path(self._unzip_dir) / "binaries" / platform_tuple / f"{identifier}{sharedLibraryExtension}"
        check_shared_library(binary, f"{self.path}: binaries/{platform_tuple}/{binary.name}")

    # -- variables ---------------------------------------------------------------------
    def variable_type(self, name: str) -> str:
        """The exchange type (FMI 2.0's name for Float64/Int32/Boolean), else the FMI 3.0 type."""
        declared = self._variable(name).type
        return EXCHANGED[declared][0] if declared in EXCHANGED else declared

    def declared_type(self, name: str) -> str:
        return self._variable(name).type

    def _ports(self, names: list[str], functions: dict[str, str]) -> list[_Port]:
        by_type: dict[str, tuple[list[int], list[int]]] = {}
        for position, name in enumerate(names):
            variable = self._variable(name)
            if variable.type not in EXCHANGED:
                raise MasterError(f"{self.name}.{name}: type {variable.type} cannot be exchanged (only Float64,"
                                  " Int32 and Boolean)")
            if variable.dimensions:
                raise MasterError(f"{self.name}.{name}: an array variable cannot be exchanged")
            vrs, positions = by_type.setdefault(variable.type, ([], []))
            vrs.append(variable.valueReference)
            positions.append(position)
        # FmuSlave.bind asks with its FMI 2.0 getter or setter names: the same role here.
        table = _GETTERS if functions.get("Real", "").startswith("fmi2Get") else _SETTERS
        return [_Port(t, vrs, pos, self._functions[table[EXCHANGED[t][0]]]) for t, (vrs, pos) in by_type.items()]

    # -- life cycle ----------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        self._start_stop = (start_time, stop_time)
        _LOG_ROUTES[id(self)] = weakref.ref(self)
        logger = _log_router()

        def instantiate() -> None:
            from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3ValueReference

            self.fmu.logMessage = logger
            self.fmu.intermediateUpdate = fmi3IntermediateUpdateCallback()
            resources = str(Path(self._unzip_dir) / "resources") + "/"
            component = self.fmu.fmi3InstantiateCoSimulation(
                self.name.encode("utf-8"), self.description.guid.encode("utf-8"), resources.encode("utf-8"),
                False, self._logging_on, False, False, (fmi3ValueReference * 0)(), 0, id(self), logger,
                self.fmu.intermediateUpdate)
            if not component:
                raise RuntimeError(self._last_message() if self.messages else "the FMU returned no instance")
            self.fmu.component = component

        self._call("fmi3InstantiateCoSimulation", instantiate)
        self._instantiated = True
        self._component = self.fmu.component
        self._do_step = self._functions["fmi3DoStep"]

    def set_values(self, values: dict[str, object]) -> None:
        for name, value in values.items():
            variable = self._variable(name)
            if variable.causality not in ("parameter", "input") and variable.initial not in ("exact", "approx"):
                raise MasterError(
                    f"{self.name}.{name}: causality {variable.causality} cannot be set (only parameters, inputs"
                    " and variables with a start value)"
                )
            kind = variable.type
            where = f"{self.name}.{name}"
            if kind in ("Float64", "Float32"):
                parsed = parse_value("Real", value, where)
            elif kind in _INTEGER_RANGES or kind == "Enumeration":
                parsed = _parse_integer(kind, value, where)
            elif kind in ("Boolean", "String"):
                parsed = parse_value(kind, value, where)
            else:
                raise MasterError(f"{where}: variables of type {kind} cannot be set")
            setter = getattr(self.fmu, f"set{'Int64' if kind == 'Enumeration' else kind}")
            vr = [variable.valueReference]
            self._call(f"setting {name} = {value!r}", lambda setter=setter, vr=vr, parsed=parsed: setter(vr, [parsed]))

    def enter_initialization(self) -> None:
        start, stop = self._start_stop
        self._call("fmi3EnterInitializationMode",
                   lambda: self.fmu.enterInitializationMode(tolerance=None, startTime=start, stopTime=stop))

    def exit_initialization(self) -> None:
        self._stepping = True  # from here on (also if it fails) fmi3Terminate is due before freeing
        self._call("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)

    # -- the hot path ------------------------------------------------------------------------
    def read_outputs(self) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi3GetFloat64")
        real = self._real_out
        if real is not None:
            status = real.function(self._component, real.vrs, real.count, self._real_out_pointer, real.count)
            if status > 1:
                self.fail("fmi3GetFloat64", status)
        self._read_ports(self._other_out)

    def read_connected(self) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi3GetFloat64")
        call, others = self._connected
        if call is not None:
            function, vrs, count, pointer = call
            status = function(self._component, vrs, count, pointer, count)
            if status > 1:
                self.fail("fmi3GetFloat64", status)
        self._read_ports(others)

    def _read_ports(self, ports) -> None:
        for port in ports:
            status = port.function(self._component, port.vrs, port.count, port.buffer, port.count)
            if status > 1:
                self.fail(port.function.__name__, status)
            self.outputs[port.span] = port.view

    def write_inputs(self) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi3SetFloat64")
        inputs = self.inputs
        real = self._real_in
        if real is not None:
            if not self._real_in_direct:
                self._real_in_values[:] = inputs[real.positions]
            status = real.function(self._component, real.vrs, real.count, self._real_in_pointer, real.count)
            if status > 1:
                self.fail("fmi3SetFloat64", status)
        for port in self._other_in:
            np.rint(inputs[port.span], out=port.view, casting="unsafe")
            status = port.function(self._component, port.vrs, port.count, port.buffer, port.count)
            if status > 1:
                self.fail(port.function.__name__, status)

    def do_step(self, time: float, step_size: float) -> None:
        if self._fatal or self._freed:
            self._require_usable("fmi3DoStep")
        flags = self._flags  # all false: a set one ends the step below and is cleared
        event, terminate, early = self._flag_pointers
        status = self._do_step(self._component, time, step_size, True, event, terminate, early, self._last_pointer)
        if status > 1:
            flags.value = 0
            self.fail("fmi3DoStep", status, time)
        if flags.value:
            event, terminate, early = bytes(flags)[:3]
            flags.value = 0
            self.step_flagged(bool(event), bool(terminate), bool(early), time, step_size)

    def step_flagged(self, event: bool, terminate: bool, early: bool, time: float, step_size: float) -> None:
        """What fmi3DoStep's flags (eventHandlingNeeded, terminateSimulation, earlyReturn)
        mean here: a StepFailed for the first and the last, else SimulationTerminated."""
        if event:
            raise StepFailed(self.name, time, "eventHandlingNeeded",
                             "fmi3DoStep: the FMU needs event handling, which this master does not offer"
                             " (it runs FMI 3.0 FMUs without event mode)")
        if early:
            raise StepFailed(self.name, time, "earlyReturn",
                             "fmi3DoStep returned early (earlyReturn) although this master does not allow"
                             " early return")
        raise SimulationTerminated(self.name, time + step_size)

    def stepping_calls(self, connected_only: bool = False):
        """As FmuSlave.stepping_calls, with FMI 3.0's calls: ``(component, fmi3DoStep,
        sets, gets, "fmi3")``; types are the FMI 3.0 ones (Float64, Int32, Boolean)."""
        if self._component is None or self._fatal or self._freed:
            return None
        for name in _STEPPING_METHODS:
            if getattr(type(self), name) is not getattr(Fmu3Slave, name) or name in vars(self):
                return None

        def entry(port):
            return port.function.__name__, port.declared, port.function, port.vrs, port.positions.tolist()

        sets = [entry(port) for port in (self._real_in, *self._other_in) if port is not None]
        if not connected_only:
            gets = [entry(port) for port in (self._real_out, *self._other_out) if port is not None]
        else:
            call, others = self._connected
            gets = []
            if call is not None:
                function, vrs, count, _ = call
                first = self._connected_first
                gets.append(("fmi3GetFloat64", "Float64", function, vrs, list(range(first, first + count))))
            gets += [entry(port) for port in others]
        return self._component, self._do_step, sets, gets, "fmi3"

    def terminate(self) -> None:
        self._terminated = True
        super().terminate()

    def free(self) -> None:
        """fmi3Terminate (unless done, or the instance never reached Step Mode or failed
        fatally), then fmi3FreeInstance: on every path, a failed run's included."""
        if not self._freed:
            _LOG_ROUTES.pop(id(self), None)
            if self._instantiated and self._stepping and not (self._terminated or self._fatal):
                self._terminated = True
                try:
                    self.fmu.terminate()
                except Exception:  # a failed FMU may refuse; freeing still follows
                    pass
        super().free()


def _parse_integer(kind: str, value: object, where: str) -> int:
    """An FMI 3.0 integer (or Enumeration, an Int64) start value within its type's range."""
    low, high = _INTEGER_RANGES.get(kind, _INTEGER_RANGES["Int64"])
    try:
        text = str(value).strip()
        number = int(text) if not isinstance(value, (int, float)) else value
    except ValueError:
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise MasterError(f"{where}: {value!r} is not an {kind}") from None
    if isinstance(number, float) and not number.is_integer():
        raise MasterError(f"{where}: {value!r} is not an {kind}")
    number = int(number)
    if not low <= number <= high:
        raise MasterError(f"{where}: {value!r} is outside the {kind} range [{low}, {high}]")
    return number
