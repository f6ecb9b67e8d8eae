"""A fixed-step co-simulation master: setup, initialize, step.

It knows nothing about files, FMI libraries or any application.  Slaves are objects with the
small interface of :class:`Slave`; connections join an output of one slave to an
input of another by name.  Every output of every slave has a place in one float64
array, ``values``; a step moves values by one gather per slave (index arrays
resolved once in the constructor) and hands the same array to the observers.

Time is ``start_time + k * step_size`` with an integer k, never accumulated.

With FMU slaves the steps themselves run in C when a compiler is at hand
(:mod:`orchestrator.stepper`), many per call and with the Python loop's results to
the bit; observers then hear of a chunk's steps, in order, after the chunk.
"""

from __future__ import annotations

import time as clock
from dataclasses import dataclass
from itertools import repeat
from typing import Iterable, Sequence

import numpy as np

from .environment import pure_python_requested
from .literals import parse_real
from .protocol import (
    ALGORITHMS,
    Connection,
    MasterError,
    Observer,
    SimulationTerminated,
    Slave,
    StepFailed,
    steps_between,
)

__all__ = [
    "ALGORITHMS",
    "Checkpoint",
    "Connection",
    "Execution",
    "MasterError",
    "Observer",
    "SimulationTerminated",
    "Slave",
    "StepFailed",
    "steps_between",
]


class Execution:
    """Couples slaves at a fixed communication step (libcosim's fixed_step_algorithm).

    ``algorithm="gauss-seidel"`` steps the slaves in the given order, each with the
    newest outputs of the ones before it; ``"jacobi"`` steps all with the values of
    the previous communication point, then moves values.  Under Jacobi (and at
    initialization) a slave with ``direct_feedthrough`` (an output declared to depend
    on an input: :mod:`orchestrator.feedthrough`) then, in system order, takes its
    inputs from the new values and its outputs are read again, without a step, so a
    feedthrough block (a sensor) adds no step of delay.
    """

    def __init__(
        self,
        slaves: Sequence[Slave],
        connections: Iterable[Connection],
        step_size: float,
        start_time: float = 0.0,
        algorithm: str = "gauss-seidel",
        observers: Iterable[Observer] = (),
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise MasterError(f"unknown algorithm {algorithm!r}: choose one of {', '.join(ALGORITHMS)}")
        step_size, start_time = parse_real(step_size, "step size"), parse_real(start_time, "start time")
        steps_between(start_time, start_time, step_size)  # validates the step size
        self.slaves = list(slaves)
        self.step_size = step_size
        self.start_time = start_time
        self.algorithm = algorithm
        self.observers = list(observers)
        self.step_index = 0
        self._by_name = {}
        for slave in self.slaves:
            if slave.name in self._by_name:
                raise MasterError(f"two instances are named {slave.name!r}")
            self._by_name[slave.name] = slave
        self.columns, self.values, self._input_indices, self._input_sources = self._wire(list(connections))
        #: Indices of the slaves whose inputs are set again after the outputs are read.
        self.feedthrough = [index for index, slave in enumerate(self.slaves)
                            if getattr(slave, "direct_feedthrough", False) is True and slave.inputs.size]
        self._kernels: dict = {}
        self._slaves_ahead: int | None = None
        self._failure: StepFailed | None = None  # a failed step: no further step until restore
        #: Set when a slave asked to end the simulation (the run ended there, cleanly).
        self.ended_by: SimulationTerminated | None = None
        self._closed = False
        self.types = [
            slave.variable_type(name) for slave in self.slaves for name in slave.output_names
        ]

    # -- setup ------------------------------------------------------------------------
    def _wire(self, connections: list[Connection]):
        offsets, columns, total = {}, [], 0
        for slave in self.slaves:
            offsets[slave.name] = total
            columns.extend(f"{slave.name}.{name}" for name in slave.output_names)
            total += len(slave.output_names)
        values = np.zeros(total)
        sources: dict[str, dict[str, int]] = {slave.name: {} for slave in self.slaves}
        for connection in connections:
            source = self._slave(connection.source_instance, connection)
            target = self._slave(connection.target_instance, connection)
            try:
                source_index = list(source.output_names).index(connection.source_variable)
            except ValueError:
                raise MasterError(
                    f"connection {connection}: {source.name} has no output {connection.source_variable!r}"
                ) from None
            if target.causality(connection.target_variable) != "input":
                raise MasterError(
                    f"connection {connection}: {target.name}.{connection.target_variable} is not an input"
                )
            source_type = source.variable_type(connection.source_variable)
            target_type = target.variable_type(connection.target_variable)
            if source_type != target_type:
                source_type = _declared_type(source, connection.source_variable, source_type)
                target_type = _declared_type(target, connection.target_variable, target_type)
                raise MasterError(f"connection {connection}: type mismatch, {source_type} -> {target_type}"
                                  " (Real/Float64, Integer/Int32 and Boolean connect only to their own kind)")
            inputs = sources[target.name]
            if connection.target_variable in inputs:
                raise MasterError(f"connection {connection}: {target.name}.{connection.target_variable} has two sources")
            inputs[connection.target_variable] = offsets[source.name] + source_index
        needed = {index for inputs in sources.values() for index in inputs.values()}
        gathers, wiring = [], []
        for slave in self.slaves:
            start, count = offsets[slave.name], len(slave.output_names)
            inputs = sources[slave.name]
            gather = np.fromiter(inputs.values(), dtype=np.intp, count=len(inputs))
            wiring.append((start, gather))
            # Inputs that are one run of the value array, in order and all Real, are
            # sent straight from it: no gather, no copy.
            run = (
                gather.size
                and np.array_equal(gather, np.arange(gather[0], gather[0] + gather.size))
                and all(target_type == "Real" for target_type in map(slave.variable_type, inputs))
            )
            view = values[gather[0] : gather[0] + gather.size] if run else None
            slave.bind(
                values[start : start + count],
                list(inputs),
                inputs=view,
                needed=[i - start for i in sorted(needed) if start <= i < start + count],
            )
            gathers.append(None if run or not gather.size else gather)
        return columns, values, gathers, wiring

    def _slave(self, name: str, connection: Connection) -> Slave:
        try:
            return self._by_name[name]
        except KeyError:
            raise MasterError(f"connection {connection}: there is no instance {name!r}") from None

    def setup(self, stop_time: float, start_values: dict[str, dict[str, object]] | None = None) -> None:
        """Experiment setup and start values (``{instance: {variable: value}}``)."""
        self._require_open()
        start_values = start_values or {}
        unknown = set(start_values) - set(self._by_name)
        if unknown:
            raise MasterError(f"start values for unknown instance(s): {', '.join(sorted(unknown))}")
        self.stop_time = parse_real(stop_time, "stop time")
        self.total_steps = steps_between(self.start_time, self.stop_time, self.step_size)
        for slave in self.slaves:
            slave.setup(self.start_time, self.stop_time)
            slave.set_start_values(start_values.get(slave.name, {}))

    # -- initialization -----------------------------------------------------------------
    def initialize(self, max_sweeps: int | None = None) -> None:
        """Move initial outputs along the connections until nothing changes."""
        self._require_open()
        for slave in self.slaves:
            slave.enter_initialization()
        sweeps = max_sweeps if max_sweeps is not None else len(self.slaves) + 2
        for slave in self.slaves:
            slave.read_outputs()
        for _ in range(sweeps):
            before = self.values.copy()
            for slave, gather in zip(self.slaves, self._input_indices):
                if gather is not None:
                    self.values.take(gather, out=slave.inputs)
                if slave.inputs.size:
                    slave.write_inputs()
            for slave in self.slaves:
                slave.read_outputs()
            self._pass_through()
            if np.array_equal(before, self.values, equal_nan=True):
                break
        else:
            raise MasterError(f"initial values still change after {sweeps} sweeps (an algebraic loop?)")
        for slave in self.slaves:
            slave.exit_initialization()
            slave.read_outputs()
        self._pass_through()
        self.step_index = 0
        for observer in self.observers:
            observer.started(self.columns, self.types, self.start_time, self.values, self.total_steps)

    def _pass_through(self) -> None:
        """Each feedthrough slave, in system order: inputs from the values, outputs read again."""
        for index in self.feedthrough:
            slave, gather = self.slaves[index], self._input_indices[index]
            if gather is not None:
                self.values.take(gather, out=slave.inputs)
            slave.write_inputs()
            slave.read_outputs()

    # -- stepping ---------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.start_time + self.step_index * self.step_size

    def step(self) -> None:
        """One communication step from t_k to t_{k+1}."""
        self.run_until(self.step_index + 1)

    def run(self) -> None:
        """Step to the stop time; observers hear of the end, with the error if any."""
        error: BaseException | None = None
        try:
            self.run_until(self.total_steps)
        except SimulationTerminated:
            pass  # a slave asked to end here: a clean end (ended_by says who and when)
        except BaseException as exc:  # KeyboardInterrupt included: observers flush
            error = exc
            raise
        finally:
            for observer in self.observers:
                observer.finished(error)

    def run_until(self, step_index: int) -> None:
        """Step until the given step index; observers hear of every step.

        Without observers that look at values (``wants_values = False``), slaves read
        only the outputs that feed a connection; all outputs are read again when the
        loop ends.  When every slave is an FmuSlave (its stepping methods not
        overridden) and a C compiler is at hand, the C kernel of
        :mod:`orchestrator.stepper` makes the steps, a chunk at a time;
        otherwise (or with ``ORCHESTRATOR_PURE_PYTHON=1``) the Python loop does, with
        the same results to the bit.
        """
        self._require_slaves_in_step()
        self._require_healthy_slaves()
        connected_only = not any(getattr(o, "wants_values", True) for o in self.observers)
        kernel = self._kernel(connected_only)
        try:
            if kernel is not None:
                self._run_kernel(kernel, step_index)
            else:
                self._run_python(step_index, connected_only)
        except StepFailed as failure:
            self._failure = failure
            self._kernels.clear()  # a kernel holds raw FMI calls of the failed instance
            raise
        except SimulationTerminated as request:
            request.time = self.time  # the communication point its step ended at
            request.args = (f"{request.instance} asked to end the simulation at t = {request.time:.9g}"
                            " (terminateSimulation)",)
            self.ended_by = request
            raise
        finally:
            if connected_only:
                for slave in self.slaves:
                    if not getattr(slave, "fatal", False):  # no call after a fatal status
                        slave.read_outputs()

    def close(self) -> None:
        """Mark the Execution as done: its slaves are (about to be) freed, so every later
        call is refused instead of reaching a freed FMU.  ``open_execution`` calls it."""
        self._closed = True
        self._kernels.clear()

    def _require_open(self) -> None:
        if self._closed:
            raise MasterError("this Execution is closed (its open_execution block ended); open a new one")

    def _require_healthy_slaves(self) -> None:
        """Refuse to step after a failed step (until a restore) or with a slave that
        failed fatally (also through a call made outside the master, e.g. set_values)."""
        self._require_open()
        if self._failure is not None:
            raise MasterError(
                f"the run failed at t = {self._failure.time:.9g} ({self._failure}); restore a checkpoint to go on"
            )
        if self.ended_by is not None:
            raise MasterError(f"the run ended: {self.ended_by}; restore a checkpoint to go on")
        for slave in self.slaves:
            if getattr(slave, "fatal", False):
                self._kernels.clear()
                status = getattr(slave, "fatal_status", "fatal")
                raise StepFailed(slave.name, self.time, status,
                                 f"the instance failed with {status} earlier and may not be called again")

    def _require_slaves_in_step(self) -> None:
        self._require_open()
        if self._slaves_ahead is not None:
            raise MasterError(
                f"the slaves are at step {self._slaves_ahead}, past step {self.step_index}: the run stopped inside"
                " a chunk of C-kernel steps (an observer raised); restore a checkpoint to go on"
            )

    def _kernel(self, connected_only: bool):
        """The C kernel for this system (built once per connected-only or full reading), or None."""
        if pure_python_requested():
            return None
        from . import stepper  # FMI-specific: imported only when a run starts

        key = (connected_only, self.algorithm, self.start_time, self.step_size)
        if key not in self._kernels:
            self._kernels[key] = stepper.kernel_for(
                self.slaves, self._input_sources, self.values, self.algorithm == "jacobi", self.start_time,
                self.step_size, connected_only, feedthrough=self.feedthrough,
            )
        return self._kernels[key]

    def _run_kernel(self, kernel, step_index: int) -> None:
        """Chunks of steps in C, then the chunk's rows to the observers in Python.

        A chunk grows from one step to ``stepper.CHUNK`` while it takes under 10 ms
        and shrinks above 50 ms (Ctrl-C stays responsive).  After a failure the
        finished steps reach the observers before the slave's StepFailed is raised.
        """
        rows, values = kernel.rows, self.values
        # Observers that take a chunk's rows at once (stepped_rows) get them in one call
        # after the others have had them row by row (a Python call per row per observer
        # cost a recorder twice the native FMUs' own stepping); if one of the others stops
        # the run, they get the rows up to and including that step.
        chunked = [o for o in self.observers if rows is not None and hasattr(o, "stepped_rows")]
        observers = [o for o in self.observers if o not in chunked]
        t0, h = self.start_time, self.step_size
        k = slaves_at = self.step_index
        chunk = 1
        try:
            while k < step_index:
                began = clock.perf_counter()
                done, failure = kernel.run(k, min(chunk, step_index - k))
                slaves_at = k + done
                first = k
                try:
                    if observers:
                        for row in rows[:done] if rows is not None else repeat(values, done):
                            k += 1
                            time = t0 + k * h
                            for observer in observers:
                                observer.stepped(k, time, row)
                    else:
                        k = slaves_at
                finally:  # also up to the step at which another observer stopped the run
                    if chunked and k > first:
                        steps = np.arange(first + 1, k + 1)
                        times = t0 + steps * h  # element by element the t0 + k * h of the loop above
                        for observer in chunked:
                            observer.stepped_rows(steps, times, rows[: k - first])
                if failure is not None:
                    kernel.raise_failure(failure, t0 + k * h)
                elapsed = clock.perf_counter() - began
                if elapsed < 0.01:
                    chunk = min(2 * chunk, kernel.max_chunk)
                elif elapsed > 0.05:
                    chunk = max(chunk // 2, 1)
        finally:
            self.step_index = k
            if slaves_at != k:
                self._slaves_ahead = slaves_at

    def _run_python(self, step_index: int, connected_only: bool) -> None:
        """The Python loop, on a plan made once: per slave the gather (or None), its
        input array and its bound methods, so a step is a handful of local calls."""
        observers = self.observers
        plan = [
            (
                gather,
                slave.inputs,
                slave.write_inputs if slave.inputs.size else None,
                slave.do_step,
                getattr(slave, "read_connected", slave.read_outputs) if connected_only else slave.read_outputs,
            )
            for slave, gather in zip(self.slaves, self._input_indices)
        ]
        values = self.values
        take = values.take
        t0, h = self.start_time, self.step_size
        jacobi = self.algorithm == "jacobi"
        feedthrough = [plan[index] for index in self.feedthrough] if jacobi else []
        k = self.step_index
        ending = None  # a SimulationTerminated: the step is completed, then the run ends
        try:
            while k < step_index:
                t = t0 + k * h
                if jacobi:
                    for gather, inputs, write, _, _ in plan:
                        if gather is not None:
                            take(gather, out=inputs)
                        if write is not None:
                            write()
                    for _, _, _, do_step, _ in plan:
                        try:
                            do_step(t, h)
                        except SimulationTerminated as request:
                            ending = ending or request
                    for _, _, _, _, read in plan:
                        read()
                    for gather, inputs, write, _, read in feedthrough:  # no step: outputs of the new inputs
                        if gather is not None:
                            take(gather, out=inputs)
                        write()
                        read()
                else:
                    for gather, inputs, write, do_step, read in plan:
                        if gather is not None:
                            take(gather, out=inputs)
                        if write is not None:
                            write()
                        try:
                            do_step(t, h)
                        except SimulationTerminated as request:
                            ending = ending or request
                        read()
                k += 1
                if observers:
                    time = t0 + k * h
                    for observer in observers:
                        observer.stepped(k, time, values)
                if ending is not None:
                    raise ending
        finally:
            self.step_index = k

    # -- checkpoints -------------------------------------------------------------------------
    def checkpoint(self) -> "Checkpoint":
        """Save every slave's FMU state and the master's own (time, values)."""
        self._require_slaves_in_step()
        if self._failure is not None:
            raise MasterError(f"no checkpoint of a failed run ({self._failure}); restore an earlier one")
        states = []
        try:
            for slave in self.slaves:
                states.append(slave.get_state())
        except BaseException:
            for slave, state in zip(self.slaves, states):
                slave.free_state(state)
            raise
        return Checkpoint(self.step_index, self.values.copy(), states, owner=id(self))

    def restore(self, checkpoint: "Checkpoint") -> None:
        """Return to a checkpoint; the run continues from its time (also after a
        failed step, unless a slave failed fatally)."""
        self._require_own(checkpoint)
        for slave, state in zip(self.slaves, checkpoint.states):
            slave.set_state(state)
        self.step_index = checkpoint.step_index
        self.values[:] = checkpoint.values
        self._slaves_ahead = None
        self._failure = None
        self.ended_by = None

    def release(self, checkpoint: "Checkpoint") -> None:
        """Free the checkpoint's FMU states; it cannot be restored afterwards."""
        self._require_own(checkpoint)
        for slave, state in zip(self.slaves, checkpoint.states):
            slave.free_state(state)
        checkpoint.states = []
        checkpoint.released = True

    def _require_own(self, checkpoint: "Checkpoint") -> None:
        self._require_open()
        if checkpoint.released:
            raise MasterError(f"the checkpoint of step {checkpoint.step_index} was released; it cannot be used")
        if checkpoint.owner != id(self) or len(checkpoint.states) != len(self.slaves):
            raise MasterError(f"the checkpoint of step {checkpoint.step_index} belongs to another Execution")

    def terminate(self) -> None:
        self._require_open()
        for slave in self.slaves:
            slave.terminate()


def _declared_type(slave: Slave, name: str, exchanged: str) -> str:
    """The type as the slave's standard names it (FMI 3.0: Float64), for messages."""
    declared = getattr(slave, "declared_type", None)
    return declared(name) if declared is not None else exchanged


@dataclass
class Checkpoint:
    """A point to return to: the step index, the values and one FMU state per slave."""

    step_index: int
    values: np.ndarray
    states: list
    owner: int = 0  # id() of the Execution that made it
    released: bool = False
