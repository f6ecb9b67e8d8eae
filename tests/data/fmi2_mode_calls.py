"""Child process of tests/fmu/test_fmi2_modes.py: every FMI 2.0 co-simulation call in every
mode a synchronous slave can be brought to, each on a fresh instance of the FMU.

    python fmi2_mode_calls.py UNPACKED_FMU_FOLDER MODE [MODE ...]

prints one JSON line per (mode, call): the status the call returned (None for
fmi2FreeInstance) and the log messages the FMU sent during it.  A crash kills this
process, not the test session, and shows as a missing line and a signal exit."""

from __future__ import annotations

import ctypes
import json
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fmpy import read_model_description

LOGGER = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
ALLOCATE = ctypes.CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FREE = ctypes.CFUNCTYPE(None, c_void_p)
STEP_FINISHED = ctypes.CFUNCTYPE(None, c_void_p, c_int)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOCATE), ("freeMemory", FREE),
                ("stepFinished", STEP_FINISHED), ("componentEnvironment", c_void_p)]


MESSAGES: list[tuple[int, str | None, str]] = []


def _log(env, instance, status, category, message) -> None:
    MESSAGES.append((status, category.decode() if category is not None else None, message.decode(errors="replace")))


LIBC = ctypes.CDLL(None)
LIBC.calloc.restype = c_void_p
LIBC.calloc.argtypes = [c_size_t, c_size_t]
LIBC.free.argtypes = [c_void_p]
CALLBACKS = Callbacks(LOGGER(_log), ALLOCATE(lambda n, size: LIBC.calloc(n, size)), FREE(lambda p: LIBC.free(p)),
                      STEP_FINISHED(0), None)


class Fmu:
    """The FMU's binary, its GUID, resource URI and a few value references."""

    def __init__(self, folder: Path) -> None:
        description = read_model_description(str(folder / "modelDescription.xml"))
        identifier = description.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{identifier}.so"))
        self.guid = description.guid.encode()
        self.resources = (folder / "resources").as_uri().encode()
        reals = [v for v in description.modelVariables if v.type == "Real"]
        self.output = next(v.valueReference for v in reals if v.causality == "output")
        self.input = next(v.valueReference for v in reals if v.causality == "input")
        self.input_start = float(next(v.start for v in reals if v.causality == "input"))
        self.lib.fmi2Instantiate.restype = c_void_p
        self.lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks), c_int, c_int]
        self.lib.fmi2FreeInstance.argtypes = [c_void_p]

    def __getattr__(self, name: str):
        function = getattr(self.lib, f"fmi2{name}")
        function.restype = c_int
        return function


def reals(*values: float):
    return (c_double * len(values))(*values)


def refs(*values: int):
    return (c_uint * len(values))(*values)


def calls(fmu: Fmu, t: float, state: c_void_p | None = None) -> dict:
    """Each call, as a function of the instance handle (arguments as a host would pass);
    ``state`` is an FMU state the instance took right after its instantiation."""
    out = reals(0.0)
    none = refs()
    return {
        "SetDebugLogging": lambda c: fmu.SetDebugLogging(c_void_p(c), 1, c_size_t(0), None),
        "SetupExperiment": lambda c: fmu.SetupExperiment(c_void_p(c), 0, c_double(0.0), c_double(0.0), 0,
                                                         c_double(0.0)),
        "EnterInitializationMode": lambda c: fmu.EnterInitializationMode(c_void_p(c)),
        "ExitInitializationMode": lambda c: fmu.ExitInitializationMode(c_void_p(c)),
        "Terminate": lambda c: fmu.Terminate(c_void_p(c)),
        "Reset": lambda c: fmu.Reset(c_void_p(c)),
        "GetReal": lambda c: fmu.GetReal(c_void_p(c), refs(fmu.output), c_size_t(1), out),
        "GetInteger": lambda c: fmu.GetInteger(c_void_p(c), none, c_size_t(0), (c_int * 1)()),
        "GetBoolean": lambda c: fmu.GetBoolean(c_void_p(c), none, c_size_t(0), (c_int * 1)()),
        "GetString": lambda c: fmu.GetString(c_void_p(c), none, c_size_t(0), (c_char_p * 1)()),
        "SetReal": lambda c: fmu.SetReal(c_void_p(c), refs(fmu.input), c_size_t(1), reals(fmu.input_start)),
        "SetInteger": lambda c: fmu.SetInteger(c_void_p(c), none, c_size_t(0), (c_int * 1)()),
        "SetBoolean": lambda c: fmu.SetBoolean(c_void_p(c), none, c_size_t(0), (c_int * 1)()),
        "SetString": lambda c: fmu.SetString(c_void_p(c), none, c_size_t(0), (c_char_p * 1)()),
        "GetFMUstate": lambda c: fmu.GetFMUstate(c_void_p(c), byref(c_void_p())),
        "SetFMUstate": lambda c: fmu.SetFMUstate(c_void_p(c), state),
        "FreeFMUstate": lambda c: fmu.FreeFMUstate(c_void_p(c), byref(state)),
        "SerializedFMUstateSize": lambda c: fmu.SerializedFMUstateSize(c_void_p(c), state, byref(c_size_t())),
        "GetDirectionalDerivative": lambda c: fmu.GetDirectionalDerivative(
            c_void_p(c), refs(fmu.output), c_size_t(1), refs(fmu.input), c_size_t(1), reals(1.0), out),
        "SetRealInputDerivatives": lambda c: fmu.SetRealInputDerivatives(
            c_void_p(c), refs(fmu.input), c_size_t(1), (c_int * 1)(1), reals(0.0)),
        "GetRealOutputDerivatives": lambda c: fmu.GetRealOutputDerivatives(
            c_void_p(c), refs(fmu.output), c_size_t(1), (c_int * 1)(1), out),
        "DoStep": lambda c: fmu.DoStep(c_void_p(c), c_double(t), c_double(0.001), 1),
        "CancelStep": lambda c: fmu.CancelStep(c_void_p(c)),
        "GetStatus": lambda c: fmu.GetStatus(c_void_p(c), 0, byref(c_int())),
        "GetRealStatus": lambda c: fmu.GetRealStatus(c_void_p(c), 2, byref(c_double())),
        "FreeInstance": lambda c: fmu.lib.fmi2FreeInstance(c_void_p(c)),
    }


def bring_to(fmu: Fmu, mode: str) -> tuple[int, float, c_void_p]:
    """A fresh instance in ``mode`` (each step of the way must succeed), its time, and
    the FMU state it took when instantiated (a state to restore is taken before an error)."""
    c = fmu.lib.fmi2Instantiate(b"probe", 1, fmu.guid, fmu.resources, byref(CALLBACKS), 0, 0)
    assert c, f"fmi2Instantiate returned NULL: {MESSAGES}"
    state = c_void_p()
    assert fmu.GetFMUstate(c_void_p(c), byref(state)) == 0, f"fmi2GetFMUstate after instantiation: {MESSAGES}"
    path = {
        "instantiated": [],
        "initialization": ["SetupExperiment", "EnterInitializationMode"],
        "step": ["SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "DoStep"],
        "terminated": ["SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "DoStep", "Terminate"],
        "error": ["SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "non-finite input",
                  "failing DoStep"],
    }[mode]
    for name in path:
        if name == "non-finite input":
            status = fmu.SetReal(c_void_p(c), refs(fmu.input), c_size_t(1), reals(float("nan")))
        elif name == "failing DoStep":
            status = fmu.DoStep(c_void_p(c), c_double(0.0), c_double(0.001), 1)
            assert status == 3, f"a step on a non-finite input returned {status}, not fmi2Error"
            continue
        else:
            status = calls(fmu, 0.0)[name](c)
        assert status == 0, f"{name} on the way to {mode} returned {status}: {MESSAGES}"
    return c, 0.001 if "DoStep" in path else 0.0, state


def main() -> int:
    fmu = Fmu(Path(sys.argv[1]).resolve())
    for mode in sys.argv[2:]:
        for name in calls(fmu, 0.0):
            c, t, state = bring_to(fmu, mode)
            MESSAGES.clear()
            status = calls(fmu, t, state)[name](c)
            print(json.dumps({"mode": mode, "call": name, "status": status, "messages": list(MESSAGES)}), flush=True)
            if name != "FreeInstance":
                fmu.lib.fmi2FreeInstance(c_void_p(c))
    return 0


if __name__ == "__main__":
    sys.exit(main())
