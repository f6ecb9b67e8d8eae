"""Run a system of FMI 2.0 and 3.0 co-simulation FMUs from an SSP file: read it, apply
parameter sets, overrides and replacements, load the FMUs into an Execution, run it
with observers.  Generic: an application's own defaults (its system file, its step
and stop time) come in as arguments."""

from __future__ import annotations

import logging
import time as clock
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Mapping, Sequence

from .fmu3_slave import Fmu3Slave, is_fmi3
from .fmu_slave import FmuSlave, read_fmu_description
from .literals import parse_real
from .master import Connection, Execution, MasterError
from .observers import CsvWriter, ProgressBar, Recorder
from .protocol import did_you_mean
from .ssp import load_ssp

LOG = logging.getLogger(__name__)

__all__ = [
    "Prepared",
    "decimation_for",
    "open_execution",
    "open_slave",
    "parse_assignment",
    "prepared_system",
    "refuse_bad_unconnected",
    "refuse_output_over_inputs",
    "resolve_connections",
    "run_components",
    "simulate",
    "split_instance_variable",
]


def split_instance_variable(name: str) -> tuple[str, str]:
    """'plant.m' -> ('plant', 'm'); the variable part may itself contain dots."""
    instance, dot, variable = name.partition(".")
    if not dot or not instance or not variable:
        raise MasterError(f"{name!r}: expected INSTANCE.VARIABLE")
    return instance, variable


def parse_assignment(text: str) -> tuple[str, str]:
    """'plant.m=2.02' -> ('plant.m', '2.02')."""
    name, equals, value = text.partition("=")
    if not equals or not name.strip():
        raise MasterError(f"--set {text!r}: expected INSTANCE.VARIABLE=VALUE")
    return name.strip(), value.strip()


@dataclass
class Prepared:
    """A system resolved for a run: components, connections and start values."""

    components: list[tuple[str, Path]]
    connections: list[Connection]
    start_values: dict[str, dict[str, object]]
    start_time: float
    stop_time: float
    step_size: float
    label: str


def simulate(
    system: str | Path,
    *,
    stop_time: float | None = None,
    step_size: float | None = None,
    parameters: Mapping[str, object] | None = None,
    algorithm: str = "gauss-seidel",
    parameter_set: str | None = None,
    replace: Mapping[str, str | Path] | None = None,
    connect: Sequence[str] = (),
    unconnected: Sequence[str] = (),
    output: str | Path | None = None,
    record: bool = True,
    output_interval: float | None = None,
    progress: bool = False,
    progress_label: str = "",
    observers: Iterable = (),
    default_stop_time: float | None = None,
    default_step_size: float | None = None,
):
    """Co-simulate an SSP system and return its results as a pandas DataFrame.

    ``system`` is an .ssp path; ``parameters`` maps ``"instance.variable"`` to a value, applied as start
    values before initialization, after the SSP's own bindings and the named
    ``parameter_set``.  ``replace`` swaps an instance's FMU (``{"plant": path}``);
    ``connect`` adds or re-routes connections (``"plant.beam_angle=controller.q1"``)
    and ``unconnected`` drops an input's connection, see :func:`resolve_connections`.
    Stop time and step size default to the SSP's DefaultExperiment, then to
    ``default_stop_time`` and ``default_step_size``.  With ``output`` the rows also stream to
    a CSV file.  ``output_interval`` (a whole number of steps) thins the rows kept in
    memory and in the CSV; the communication step stays as it is.  The DataFrame's ``attrs`` hold ``wall_time`` (s), ``steps``,
    ``algorithm`` and ``system``.  With ``record=False`` nothing is kept in memory and
    None is returned (for long runs streamed to CSV).
    """
    if output is not None:
        refuse_output_over_inputs(Path(output), [Path(system), *(Path(p) for p in (replace or {}).values())])
    with prepared_system(
        system, stop_time, step_size, parameters, parameter_set, replace, connect, unconnected,
        default_stop_time=default_stop_time, default_step_size=default_step_size,
    ) as prepared:
        decimation = decimation_for(output_interval, prepared.step_size)
        return run_components(
            prepared.components,
            prepared.connections,
            prepared.start_values,
            start_time=prepared.start_time,
            stop_time=prepared.stop_time,
            step_size=prepared.step_size,
            algorithm=algorithm,
            output=output,
            record=record,
            decimation=decimation,
            progress=progress,
            progress_label=progress_label,
            observers=observers,
            label=prepared.label,
        )


def refuse_output_over_inputs(output: Path, inputs: Sequence[Path]) -> None:
    """A result file may not replace a file the run reads (the system, an FMU)."""
    import os

    for path in inputs:
        same = os.path.exists(output) and os.path.exists(path) and os.path.samefile(output, path)
        if same or os.path.abspath(output) == os.path.abspath(path):
            raise MasterError(f"--output {output}: that is an input of the run ({path}); choose another file")


def decimation_for(output_interval: float | None, step_size: float) -> int:
    """Steps per result row for an output interval (None: every step)."""
    if output_interval is None:
        return 1
    output_interval = parse_real(output_interval, "output interval")
    ratio = output_interval / step_size
    decimation = round(ratio) if ratio == ratio and abs(ratio) < 1e15 else 0
    if decimation < 1 or abs(decimation - ratio) > 1e-6:
        raise MasterError(f"output interval {output_interval!r} is not a whole number of {step_size!r} s steps")
    return decimation


@contextmanager
def prepared_system(
    system: str | Path,
    stop_time: float | None = None,
    step_size: float | None = None,
    parameters: Mapping[str, object] | None = None,
    parameter_set: str | None = None,
    replace: Mapping[str, str | Path] | None = None,
    connect: Sequence[str] = (),
    unconnected: Sequence[str] = (),
    *,
    default_stop_time: float | None = None,
    default_step_size: float | None = None,
) -> Iterator[Prepared]:
    """Read the SSP, apply parameter set, overrides and replacements (files extracted
    for the duration of the ``with`` block).  Stop time and step: as given, else the
    SSP's DefaultExperiment, else the defaults given here, else an error."""
    path = Path(system)
    with load_ssp(path) as loaded:
        spec = loaded.spec
        start_values: dict[str, dict[str, object]] = {c.name: dict(c.start_values) for c in spec.components}
        chosen_set: dict[str, dict[str, object]] = {}
        if parameter_set is not None:
            if parameter_set not in spec.parameter_sets:
                known = ", ".join(sorted(spec.parameter_sets)) or "none"
                raise MasterError(f"{path}: no parameter set {parameter_set!r} (it has: {known})")
            chosen_set = spec.parameter_sets[parameter_set]
            for instance, values in chosen_set.items():
                start_values[instance].update(values)
        components = [(c.name, Path(c.fmu)) for c in spec.components]
        replaced = {}
        for instance, fmu in (replace or {}).items():
            if instance not in start_values:
                raise MasterError(f"cannot replace {instance!r}: there is no such instance in {path.name}")
            read_fmu_description(Path(fmu))  # a one-line error for a file that is no FMU
            components = [(name, Path(fmu) if name == instance else f) for name, f in components]
            # The SSP's bindings were for the old FMU; a parameter set the caller named
            # is asked for by name, so it applies to the new one too.
            start_values[instance] = dict(chosen_set.get(instance, {}))
            replaced[instance] = Path(fmu)
        for name, value in (parameters or {}).items():
            instance, variable = split_instance_variable(name)
            if instance not in start_values:
                hint = did_you_mean(instance, list(start_values))
                raise MasterError(f"--set {name}: there is no instance {instance!r} in {path.name}{hint}")
            start_values[instance][variable] = value
        refuse_bad_unconnected(unconnected, components, spec.connections, connect, path.name)
        connections = resolve_connections(spec.connections, replaced, connect, unconnected)
        step = parse_real(_first_given(step_size, spec.step_size, default_step_size, what=f"{path.name}: step size"),
                          "step size")
        stop = parse_real(_first_given(stop_time, spec.stop_time, default_stop_time, what=f"{path.name}: stop time"),
                          "stop time")
        yield Prepared(components, connections, start_values, spec.start_time, stop, step, str(path))


def refuse_bad_unconnected(
    unconnected: Sequence[str],
    components: Sequence[tuple[str, Path]],
    connections: Sequence[Connection],
    connect: Sequence[str],
    system: str,
) -> None:
    """``--unconnected`` names an input that a connection feeds (of the system or a
    ``--connect``), or a connection's target that a swapped-in FMU does not have; anything
    else (an output, a parameter, an input without a connection, a name that does not
    exist) would be dropped silently: refused."""
    fmus = dict(components)
    fed = {(c.target_instance, c.target_variable) for c in connections}
    for text in connect:
        source, equals, target = text.partition("=")
        instance, dot, variable = target.strip().partition(".")
        if equals and dot:
            fed.add((instance, variable))
    for text in unconnected:
        instance, variable = split_instance_variable(text.strip())
        if instance not in fmus:
            hint = did_you_mean(instance, list(fmus))
            raise MasterError(f"--unconnected {text}: there is no instance {instance!r} in {system}{hint}")
        declared = {v.name: v for v in read_fmu_description(fmus[instance]).modelVariables}
        found = declared.get(variable)
        if found is None and (instance, variable) in fed:
            continue  # a connection of the system to a swapped-in FMU that lacks the input: dropped
        if found is None:
            hint = did_you_mean(variable, list(declared))
            raise MasterError(f"--unconnected {text}: {Path(fmus[instance]).name} has no variable {variable!r}{hint}")
        if found.causality != "input":
            article = "an" if found.causality[0] in "aeiou" else "a"
            raise MasterError(f"--unconnected {text}: {instance}.{variable} is {article} {found.causality}, not an"
                              " input (only an input's connection can be dropped)")
        if (instance, variable) not in fed:
            raise MasterError(f"--unconnected {text}: no connection feeds {instance}.{variable} (it is unconnected"
                              " already)")


def _first_given(*candidates: float | None, what: str) -> float:
    for value in candidates:
        if value is not None:
            return value
    raise MasterError(f"{what} is not given and the system file has none")


def resolve_connections(
    connections: Sequence[Connection],
    replaced: Mapping[str, Path],
    connect: Sequence[str] = (),
    unconnected: Sequence[str] = (),
) -> list[Connection]:
    """The system's connections after ``--connect SRC=DST``, ``--unconnected DST`` and
    FMU replacements.

    A ``--connect`` re-routes its target input (an input has one source); an
    ``--unconnected`` input loses its connection and keeps its start value.  After a
    replacement, connections whose variables the new FMU has under the same names stay;
    any other connection of a replaced instance is an error that says how to map it.
    """
    result = list(connections)
    for text in connect:
        source, equals, target = text.partition("=")
        if not equals:
            raise MasterError(f"--connect {text!r}: expected SRC_INSTANCE.OUTPUT=DST_INSTANCE.INPUT")
        source_instance, source_variable = split_instance_variable(source.strip())
        target_instance, target_variable = split_instance_variable(target.strip())
        result = [c for c in result if (c.target_instance, c.target_variable) != (target_instance, target_variable)]
        result.append(Connection(source_instance, source_variable, target_instance, target_variable))
    for text in unconnected:
        target = split_instance_variable(text.strip())
        result = [c for c in result if (c.target_instance, c.target_variable) != target]
    if not replaced:
        return result
    names = {instance: {v.name for v in read_fmu_description(fmu).modelVariables} for instance, fmu in replaced.items()}
    routed = {text.partition("=")[0].strip() for text in connect}
    kept, stale = [], []
    for c in result:
        ends = ((c.source_instance, c.source_variable), (c.target_instance, c.target_variable))
        missing = [f"{i}.{v}" for i, v in ends if i in names and v not in names[i]]
        if not missing:
            kept.append(c)
        elif f"{c.source_instance}.{c.source_variable}" in routed:
            continue  # its source was routed elsewhere by --connect
        else:
            stale.append(f"{c} ({' and '.join(missing)} does not exist)")
    if stale:
        raise MasterError(
            f"{len(stale)} connection(s) do not fit the replacement FMU: {stale[0]}"
            + (f" and {len(stale) - 1} more" if len(stale) > 1 else "")
            + "; map them with --connect SRC.OUTPUT=DST.INPUT or drop an input's connection with --unconnected DST.INPUT"
        )
    return kept


def open_slave(fmu: Path, name: str) -> FmuSlave:
    """The slave for an FMU of either version, as its model description declares."""
    return Fmu3Slave(fmu, name) if is_fmi3(fmu) else FmuSlave(fmu, name)


@contextmanager
def open_execution(
    components: Sequence[tuple[str, Path]],
    connections: Sequence[Connection],
    start_values: Mapping[str, Mapping[str, object]],
    *,
    start_time: float,
    stop_time: float,
    step_size: float,
    algorithm: str = "gauss-seidel",
    observers: Iterable = (),
) -> Iterator[Execution]:
    """Load the FMUs into an Execution that is set up (start values applied) but not
    yet initialized; the FMUs are freed when the ``with`` block ends, whatever happens.

    For stepping by hand, e.g. with checkpoints::

        with open_execution(...) as execution:
            execution.initialize()
            execution.run_until(10_000)
            saved = execution.checkpoint()
    """
    slaves: list[FmuSlave] = []
    execution = None
    try:
        for name, fmu in components:
            slaves.append(open_slave(Path(fmu), name))
        execution = Execution(slaves, connections, step_size, start_time, algorithm, observers)
        execution.setup(stop_time, {name: dict(values) for name, values in start_values.items()})
        yield execution
    finally:
        if execution is not None:
            execution.close()
        for slave in slaves:
            slave.free()


def run_components(
    components: Sequence[tuple[str, Path]],
    connections: Sequence[Connection],
    start_values: Mapping[str, Mapping[str, object]],
    *,
    output: str | Path | None = None,
    record: bool = True,
    decimation: int = 1,
    progress: bool = False,
    observers: Iterable = (),
    label: str = "",
    progress_label: str = "",
    **setup,
):
    """Run FMU instances to the stop time; a DataFrame of the results (or None).

    ``setup`` is what :func:`open_execution` takes besides the observers: start_time,
    stop_time, step_size and algorithm."""
    attached = list(observers)
    recorder = Recorder(decimation) if record else None
    if recorder is not None:
        attached.append(recorder)
    if output is not None:
        attached.append(CsvWriter(Path(output), decimation=decimation))
    if progress:
        attached.append(ProgressBar(label=progress_label))
    began = clock.perf_counter()
    with open_execution(components, connections, start_values, observers=attached, **setup) as execution:
        execution.initialize()
        execution.run()
        execution.terminate()
    if execution.ended_by is not None:
        LOG.warning("%s; the run stops there, rows up to it are kept", execution.ended_by)
    wall_time = clock.perf_counter() - began
    if recorder is None:
        return None
    frame = recorder.to_dataframe()
    frame.attrs.update(wall_time=wall_time, steps=execution.step_index, algorithm=execution.algorithm, system=label,
                       ended_by=str(execution.ended_by) if execution.ended_by is not None else None)
    return frame
