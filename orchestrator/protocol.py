"""What the master and its slaves and observers agree on: the protocols, the
connection type, the errors and the step arithmetic.

Nothing here knows FMI, files or any application; :mod:`orchestrator.master` drives objects of
these shapes and :mod:`orchestrator.fmu_slave` is one implementation of :class:`Slave`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence

if TYPE_CHECKING:  # annotations only: the command line starts without numpy
    import numpy as np

__all__ = [
    "ALGORITHMS",
    "Connection",
    "MasterError",
    "Observer",
    "OutputFailed",
    "SimulationTerminated",
    "Slave",
    "StepFailed",
    "did_you_mean",
    "steps_between",
]

#: The coupling algorithms of :class:`orchestrator.master.Execution`.
ALGORITHMS = ("gauss-seidel", "jacobi")


class MasterError(Exception):
    """A problem with the system as given (names, types, times); one line, no traceback."""


class StepFailed(Exception):
    """A slave failed during the run; carries the instance, the time and the status."""

    def __init__(self, instance: str, time: float, status: str, detail: str = "") -> None:
        self.instance, self.time, self.status, self.detail = instance, time, status, detail
        message = f"{instance} returned {status} at t = {time:.9g}"
        super().__init__(f"{message}: {detail}" if detail else message)


class SimulationTerminated(Exception):
    """A slave asked to end the simulation (FMI 3.0's terminateSimulation): the step it
    asked in is completed by every slave, then the run ends cleanly there."""

    def __init__(self, instance: str, time: float) -> None:
        self.instance, self.time = instance, time
        super().__init__(f"{instance} asked to end the simulation at t = {time:.9g} (terminateSimulation)")


class OutputFailed(Exception):
    """A result file could not be written (disk full, an I/O error); the run stops, the
    file keeps its complete rows."""


class Slave(Protocol):
    """What the master needs of a co-simulation slave.

    ``bind`` is called once with the slice of the master's value array that holds
    the slave's outputs (all of them, in ``output_names`` order), the names of the
    inputs it receives, optionally ``inputs``, a view of the value array to send them
    from, and ``needed``, the positions of its outputs that feed a connection.
    After that ``read_outputs`` fills the outputs' slice and ``write_inputs`` sends
    ``inputs`` (a float64 array in ``input_names`` order; the slave makes its own
    when none is given).  A slave may offer ``read_connected`` (only the ``needed``
    outputs), which the master uses when no observer looks at the values.
    """

    name: str
    output_names: Sequence[str]
    inputs: np.ndarray

    def variable_type(self, name: str) -> str: ...
    def causality(self, name: str) -> str: ...
    def bind(
        self, outputs: np.ndarray, input_names: Sequence[str], inputs: np.ndarray | None = None, needed=()
    ) -> None: ...
    def setup(self, start_time: float, stop_time: float) -> None: ...
    def set_start_values(self, values: dict[str, object]) -> None: ...
    def enter_initialization(self) -> None: ...
    def exit_initialization(self) -> None: ...
    def read_outputs(self) -> None: ...
    def write_inputs(self) -> None: ...
    def do_step(self, time: float, step_size: float) -> None: ...
    def terminate(self) -> None: ...

    # Optional: fatal -> bool, True once the slave may not be called again (FMI's
    # fmi2Fatal); the master then refuses to step instead of calling it, and names the
    # status fatal_status (a str, default "fatal").
    #
    # Needed only for Execution.checkpoint/restore/release:
    #   get_state() -> handle, set_state(handle), free_state(handle)
    #
    # Optional: declared_type(name) -> the type as the slave's own standard names it
    # (e.g. FMI 3.0's Float64 for an exchanged Real), for messages.
    #
    # do_step may raise SimulationTerminated after its step (the slave asks to end the
    # run): the master completes that communication step with the other slaves first.
    #
    # Optional, for the C stepping kernel (orchestrator.stepper):
    #   stepping_calls(connected_only) -> (component, do_step, sets, gets[, abi]) or None
    #       the raw calls that make up write_inputs, do_step and read_outputs
    #       (read_connected if connected_only), abi "fmi2" (the default) or "fmi3" saying which
    #       calling convention they follow; None means "step me through my Python methods";
    #   fail(call_name, status, time=nan) -> raises the StepFailed for a failed call;
    #   step_flagged(event, terminate, early, time, step_size) (abi "fmi3") -> raises
    #       what fmi3DoStep's flags eventHandlingNeeded, terminateSimulation, earlyReturn mean.


class Observer(Protocol):
    """Receives the system's values after initialization and after every step.

    ``values`` is valid during the call only (copy what you keep).  Steps arrive in
    order, but with the C kernel a chunk's steps arrive after the slaves made them
    all: an observer reads values, it does not act on the slaves.  One that raises
    (e.g. StopOnSignal's KeyboardInterrupt) stops the run at that step; the slaves
    may then be ahead, and only ``restore`` of a checkpoint lets the run go on.
    An observer with ``wants_values = False`` lets the master skip the outputs no
    connection needs.  An observer may also have ``stepped_rows(steps, times, rows)``
    (arrays: the step numbers, their times, one row of values per step): the C kernel
    then hands it each chunk in one call instead of ``stepped`` per row.
    """

    def started(
        self, columns: Sequence[str], types: Sequence[str], time: float, values: np.ndarray, total_steps: int
    ) -> None: ...
    def stepped(self, step: int, time: float, values: np.ndarray) -> None: ...
    def finished(self, error: BaseException | None) -> None: ...


@dataclass(frozen=True)
class Connection:
    """source_instance.source_variable -> target_instance.target_variable."""

    source_instance: str
    source_variable: str
    target_instance: str
    target_variable: str

    def __str__(self) -> str:
        return f"{self.source_instance}.{self.source_variable} -> {self.target_instance}.{self.target_variable}"


def did_you_mean(name: str, candidates: Sequence[str]) -> str:
    """' (did you mean 'X'?)' for the closest candidate (case differences first), else ''."""
    import difflib

    candidates = list(candidates)
    folded = [c for c in candidates if c.lower() == name.lower()]
    close = folded or difflib.get_close_matches(name, candidates, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """The whole number of steps from start to stop; refuses a fractional one."""
    if not (math.isfinite(step_size) and step_size > 0.0):
        raise MasterError(f"step size must be a positive number (got {step_size!r})")
    if not (math.isfinite(start_time) and math.isfinite(stop_time)) or stop_time < start_time:
        raise MasterError(f"stop time {stop_time!r} must be a number >= start time {start_time!r}")
    exact = (stop_time - start_time) / step_size
    steps = round(exact)
    if abs(steps - exact) > 1e-6:
        raise MasterError(
            f"stop time {stop_time!r} is not a whole number of {step_size!r} s steps from {start_time!r}"
        )
    return steps
