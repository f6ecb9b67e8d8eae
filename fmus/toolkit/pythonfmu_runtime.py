"""The runtime inside each pythonfmu FMU of the project: pythonfmu under a private name,
variable registration from a parameter dataclass, validation that names the bad
variable, and the controllers' common slave.

The build stages this file into each FMU under a name of its own
(``<prefix>_runtime``) and ships pythonfmu beside it as ``<prefix>_pythonfmu``, so two
of our FMUs, or ours and another vendor's pythonfmu FMU, never share a module in one
interpreter (pythonfmu's builder, ``pythonfmu/builder.py``, ships it as
``resources/pythonfmu/``, which every FMU puts on the one ``sys.path``).  While
pythonfmu's builder imports the slave script, the private copy does not exist yet
and the installed pythonfmu is used.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from dataclasses import fields
from pathlib import Path

_PREFIX = __name__.rsplit("_runtime", 1)[0]
if (Path(__file__).parent / f"{_PREFIX}_pythonfmu").is_dir():  # inside the FMU
    _pythonfmu = importlib.import_module(f"{_PREFIX}_pythonfmu")
else:  # at build time, inside pythonfmu's builder
    _pythonfmu = importlib.import_module("pythonfmu")

Fmi2Slave = _pythonfmu.Fmi2Slave
Fmi2Causality = _pythonfmu.Fmi2Causality
Fmi2Variability = _pythonfmu.Fmi2Variability
Real = _pythonfmu.Real
Integer = _pythonfmu.Integer
Boolean = _pythonfmu.Boolean
DefaultExperiment = _pythonfmu.DefaultExperiment
Fmi2Status = importlib.import_module(f"{_pythonfmu.__name__}.enums").Fmi2Status

__all__ = [
    "accepted_parameters",
    "Boolean",
    "CommunicationGrid",
    "ControllerCycles",
    "DefaultExperiment",
    "FastRealAccess",
    "Fmi2Causality",
    "Fmi2Slave",
    "Fmi2Status",
    "Fmi2Variability",
    "Integer",
    "Real",
    "capture_state",
    "current_parameters",
    "describe",
    "register_parameters",
    "refuse",
    "register_signals",
    "report",
    "restore_variables",
]

_VARIABLE_TYPES = {"float": Real, "int": Integer, "bool": Boolean}


def describe(text: str, unit: str) -> str:
    """pythonfmu writes no unit attribute: the unit goes into the description."""
    return f"{text} [{unit}]" if unit else text


class CommunicationGrid:
    """Communication points as t0 + k h with an integer k, whatever the master's
    floating-point time arithmetic.

    Masters compute their times differently (k*h, t += h, integer nanoseconds); the
    results differ in the last bits, and the q2 loop at the edge of convergence lifts
    last-bit differences by orders of magnitude.  A step size within 1e-12 of a
    12-digit decimal is taken as that decimal (h0, from the first step), a step within
    1e-9 of h0 as h0, and a time within 1e-9 s of t0 + k h0 as that grid point.  Any
    other time or step (a variable-step master) is used as given.
    """

    TOLERANCE = 1e-9

    def __init__(self, start: float = 0.0) -> None:
        self.start = start
        self.step: float | None = None

    def snap(self, time: float, step: float) -> tuple[float, float]:
        if not (0.0 < step < math.inf):
            return time, step  # no grid from a step like that (the caller refuses it)
        h0 = self.step
        if h0 is None:
            decimal = float(f"{step:.12g}")
            h0 = self.step = decimal if abs(decimal - step) <= 1e-12 * abs(step) else step
        if abs(step - h0) <= 1e-9 * h0:
            step = h0
        k = round((time - self.start) / h0)
        grid = self.start + k * h0
        if abs(time - grid) <= self.TOLERANCE:
            time = grid
        return time, step

    def snapshot(self) -> list:
        return [self.start, self.step]

    def restore(self, snapshot: list) -> None:
        self.start, self.step = snapshot


class FastRealAccess:
    """Mixin: Real values by value reference through tables made once.

    pythonfmu's get_real/set_real check each variable's type and call a lambda per
    value on every call; these run for every value of every step.  A value reference
    that is not a Real (or does not exist) raises KeyError, so the call still fails.
    """

    def prepare_real_access(self) -> None:
        reals = {vr: v for vr, v in self.vars.items() if isinstance(v, Real)}
        self._real_names = {vr: v.local_name for vr, v in reals.items()}
        # A plain attribute is set directly; a tunable parameter keeps its checking setter.
        self._real_setters = {
            vr: (v.setter if getattr(v.setter, "checks", False) else v.local_name)
            for vr, v in reals.items()
            if v.setter is not None
        }

    def get_real(self, vrs):
        names = self._real_names
        return [getattr(self, names[vr]) for vr in vrs]

    def set_real(self, vrs, values):
        setters = self._real_setters
        for vr, value in zip(vrs, values):
            setter = setters[vr]
            if setter.__class__ is str:
                setattr(self, setter, value)
            else:
                setter(value)


def register_parameters(slave, parameter_class, setter_hook) -> None:
    """Register every field of ``parameter_class`` as an FMI parameter of ``slave``.

    Values live as attributes of the slave (pythonfmu's getters read them).  Once
    ``slave.running()`` is true (after initialization), a tunable parameter goes
    through ``setter_hook(name, value)``, which validates it and takes it over, and a
    fixed one is refused.
    """
    defaults = parameter_class()
    for f in fields(parameter_class):
        name = f.name
        setattr(slave, name, getattr(defaults, name))
        variability = f.metadata["variability"]
        slave.register_variable(
            _VARIABLE_TYPES[f.type](
                name,
                causality=Fmi2Causality.parameter,
                variability=getattr(Fmi2Variability, variability),
                description=describe(f.metadata["description"], f.metadata["unit"]),
                setter=_checked_setter(slave, name, variability == "tunable", setter_hook),
            )
        )


def _checked_setter(slave, name, tunable, hook):
    def set_value(value):
        if not slave.running():
            setattr(slave, name, value)
        elif tunable:
            setattr(slave, name, value)
            hook(name, value)
        else:
            refuse(slave, f"{name} is a fixed parameter: it can only be set before initialization ends")

    set_value.checks = True
    return set_value


def register_signals(slave, causality, signals, variability=None) -> None:
    """Register inputs or outputs given as (name, type, description, unit, start)."""
    for name, kind, text, unit, start in signals:
        setattr(slave, name, start)
        slave.register_variable(
            kind(name, causality=causality, variability=variability, description=describe(text, unit))
        )


INTERNAL_KEY = "__internal__"
#: Set to 0 by hosts that show the FMI log themselves (the tora-cosim CLI does).
STDERR_SWITCH = "TORA_COSIM_FMU_STDERR"


def report(slave, message: str, status) -> None:
    """Log through the FMI logger and, for warnings and errors, also to stderr.

    pythonfmu 0.7.0 forwards a slave's log messages only when the host has turned
    debug logging on (the queue is drained in ``clearLogBuffer``,
    pythonfmu/pythonfmu-export/src/pythonfmu/PySlaveInstance.cpp); without the
    stderr copy, ``fmpy simulate`` would show a bare status code.  Listed with the
    other pythonfmu workarounds in ``fmus/toolkit/pythonfmu_compat.py``.
    """
    slave.log(f"{slave.instance_name}: {message}", status)
    if status >= Fmi2Status.warning and os.environ.get(STDERR_SWITCH, "1") != "0":
        print(f"[{slave.modelName} {slave.instance_name}] {message}", file=sys.stderr, flush=True)


def refuse(slave, message: str):
    """Report an error and raise: a pythonfmu slave cannot return fmi2Error, and
    pythonfmu turns every exception into fmi2Fatal (``handle_py_exception`` in
    pythonfmu/pythonfmu-export/src/pythonfmu/PySlaveInstance.cpp); the loader shim
    then keeps every further call away from the instance."""
    report(slave, message, Fmi2Status.error)
    raise ValueError(message)


def capture_state(slave, internal) -> dict:
    """A JSON-serializable FMU state: every variable's value plus the slave's internals."""
    state = {variable.name: variable.getter() for variable in slave.vars.values()}
    state[INTERNAL_KEY] = internal
    return state


def restore_variables(slave, state: dict):
    """Put every variable's value back (bypassing setter hooks); returns the internals."""
    for variable in slave.vars.values():
        if variable.name in state:
            setattr(slave, variable.local_name, state[variable.name])
    return state.get(INTERNAL_KEY)


def current_parameters(slave, parameter_class):
    """The parameter dataclass filled from the slave's attributes."""
    return parameter_class(**{f.name: getattr(slave, f.name) for f in fields(parameter_class)})


def accepted_parameters(slave, parameter_class):
    """The slave's parameters at the end of initialization, or a refusal naming each problem."""
    params = current_parameters(slave, parameter_class)
    problems = params.problems()
    if problems:
        refuse(slave, "; ".join(problems))
    return params


class ControllerCycles:
    """Mixin: the life cycle both controller slaves share, around a control law.

    A slave class sets ``PARAMETERS`` (its parameter dataclass), ``x_star_of`` (Kc, Dc,
    Jc -> x*) and implements ``make_law(params)`` and ``write_outputs(result)``; it registers
    its variables itself (the model description is read from its own script).  Here:
    initialization refuses bad parameters and starts the law, tunable parameters are
    checked and taken over during the run, every step is one control cycle at the
    communication point, and the FMU state holds the law's snapshot.
    """

    PARAMETERS: type

    def make_law(self, params):  # pragma: no cover - each controller has its own
        raise NotImplementedError

    def write_outputs(self, result) -> None:  # pragma: no cover - each controller has its own
        raise NotImplementedError

    def x_star_of(self, params) -> float:  # pragma: no cover - each controller has its own
        raise NotImplementedError

    # -- initialization ------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = start_time
        self._grid = CommunicationGrid(start_time)

    def enter_initialization_mode(self):
        self._law = None

    def exit_initialization_mode(self):
        params = accepted_parameters(self, self.PARAMETERS)
        self._law = self.make_law(params)
        self.x_star = self._law.x_star
        self.write_outputs(self._law.initial_outputs(self._start_time))

    def get_real(self, vrs):
        if self._law is None:  # initialization mode: x_star follows Kc, Dc, Jc
            params = current_parameters(self, self.PARAMETERS)
            if not params.problems():
                self.x_star = self.x_star_of(params)
        return super().get_real(vrs)

    def _parameter_changed(self, name, value):
        law = self._law
        if law is None:
            return
        params = current_parameters(self, self.PARAMETERS)
        problems = params.problems()
        if problems:
            setattr(self, name, getattr(law.params, name))
            refuse(self, "; ".join(problems))
        law.params = params
        law.apply_parameters()

    def running(self):
        return self._law is not None

    # -- stepping --------------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        law = self._law
        time = self._grid.snap(current_time, step_size)[0]
        try:
            result = law.cycle(
                time,
                (self.q1, self.q2, self.q3),
                (self.dq1, self.dq2, self.dq3),
                (self.ddq1, self.ddq2, self.ddq3),
                self._result,
            )
        except (ArithmeticError, ValueError) as error:  # the law's InputError is a ValueError
            report(self, str(error), Fmi2Status.error)
            return False
        if result.saturated and law.saturation_count == 1:
            report(
                self,
                f"|Q1| saturated at Q1_max = {law.params.Q1_max!r} at t = {current_time!r}"
                " (further saturations are counted, not logged)",
                Fmi2Status.warning,
            )
        self.write_outputs(result)
        return True

    # -- FMU state (canGetAndSetFMUstate, canSerializeFMUstate) ------------------------
    def _get_fmu_state(self):
        internal = {
            "start_time": self._start_time,
            "grid": self._grid.snapshot(),
            "law": None if self._law is None else self._law.snapshot(),
        }
        return capture_state(self, internal)

    def _set_fmu_state(self, state):
        internal = restore_variables(self, state)
        self._start_time = internal["start_time"]
        self._grid.restore(internal["grid"])
        if internal["law"] is None:
            self._law = None
            return
        self._law = self.make_law(current_parameters(self, self.PARAMETERS))
        self._law.restore(internal["law"])
