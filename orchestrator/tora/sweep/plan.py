"""The plan of a sweep: every run, its typed parameters and its key, each run made
from its index when it is needed (a sweep's memory does not grow with its size)."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

import numpy as np

from ...fmu3_slave import exchange_type
from ...fmu_slave import parse_value, read_fmu_description
from ...protocol import ALGORITHMS, MasterError, steps_between
from ...session import split_instance_variable
from ...ssp import load_ssp
from ..constants import DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, MODE_PARAMETER, MODES
from .spec import (
    DEFAULT_MODE,
    TIMING_COLUMNS,
    LinearAxis,
    SweepError,
    SweepSpec,
    metric_columns,
    parse_modes,
    parse_values,
)

__all__ = ["Draws", "Plan", "Run", "Runs", "SystemInfo", "TypedAxis", "plan_runs", "run_key"]


@dataclass
class SystemInfo:
    """What the client knows of the system: variables and defaults per instance."""

    path: Path
    variables: dict[str, dict[str, object]]  # instance -> variable name -> fmpy ScalarVariable
    ssp_start: dict[str, dict[str, object]]  # instance -> SSP start values
    parameter_sets: set[str]
    step_size: float | None
    start_time: float
    stop_time: float | None
    digest: str | None = None  # SHA-256 of the system file

    @classmethod
    def read(cls, path: Path) -> "SystemInfo":
        with load_ssp(Path(path)) as loaded:
            spec = loaded.spec
            variables, starts = {}, {}
            for component in spec.components:
                description = read_fmu_description(component.fmu)
                variables[component.name] = {v.name: v for v in description.modelVariables}
                starts[component.name] = dict(component.start_values)
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return cls(Path(path), variables, starts, set(spec.parameter_sets), spec.step_size, spec.start_time,
                   spec.stop_time, digest)

    def variable(self, name: str, option: str):
        instance, variable = split_instance_variable(name)
        if instance not in self.variables:
            raise SweepError(f"{option} {name}: there is no instance {instance!r} in {self.path.name}")
        found = self.variables[instance].get(variable)
        if found is None:
            raise SweepError(f"{option} {name}: no such variable in instance {instance!r}")
        if found.causality not in ("parameter", "input") and found.initial not in ("exact", "approx"):
            raise SweepError(f"{option} {name}: causality {found.causality} cannot be set")
        return found

    def kind(self, name: str, option: str) -> str:
        """The variable's type by FMI 2.0's name (an FMI 3.0 Float64 is a Real)."""
        return exchange_type(self.variable(name, option).type)

    def typed(self, name: str, value: object, option: str) -> object:
        """The value as the FMU variable's type (what the slave would make of it)."""
        kind = self.kind(name, option)
        if kind == "Boolean" and isinstance(value, float):
            raise SweepError(f"{option} {name}: Boolean values are true or false, not a range")
        try:
            return parse_value(kind, value, f"{option} {name}")
        except MasterError as error:
            raise SweepError(str(error)) from None

    def default(self, name: str, option: str) -> float:
        """The default of a Real parameter: the SSP's binding, else the FMU's start value."""
        variable = self.variable(name, option)
        if exchange_type(variable.type) != "Real":
            raise SweepError(f"{option} {name}: only Real parameters can be scaled (it is {variable.type})")
        instance, _, short = name.partition(".")
        value = self.ssp_start.get(instance, {}).get(short, variable.start)
        if value is None:
            raise SweepError(f"{option} {name}: the variable has no start value to scale")
        return float(value)


def _canonical(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def run_key(parameters: Mapping[str, object], mode: str, stop_time: float, step_size: float, algorithm: str,
            parameter_set: str | None = None, system: str | None = None) -> str:
    """A stable id of a run: parameter values + mode + stop time, step, algorithm, and
    the system file's content digest (rebuilt FMUs are new runs)."""
    document = {
        "system": system,
        "parameters": [[name, _canonical(parameters[name])] for name in sorted(parameters)],
        "mode": mode,
        "stop_time": repr(float(stop_time)),
        "step_size": repr(float(step_size)),
        "algorithm": algorithm,
        "parameter_set": parameter_set,
    }
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class Run:
    """One planned run: what the worker needs and the row's leading columns."""

    key: str
    mode: str
    parameters: dict[str, object]  # everything set for the run, controller.adaptive of the mode included
    head: dict[str, object]  # the row's columns before the metrics
    grid_position: tuple[int, ...] = ()
    index: int = 0  # the run's place in the plan

    def task(self, stop_time: float, step_size: float, algorithm: str, parameter_set: str | None) -> dict:
        return {
            "key": self.key,
            "parameters": dict(self.parameters),
            "stop_time": stop_time,
            "step_size": step_size,
            "algorithm": algorithm,
            "parameter_set": parameter_set,
        }


#: A random item of the plan: name, LOW, HIGH, whether it is a factor on the default.
RandomItem = tuple[str, float, float, bool]


class Draws:
    """The random points of a sweep, drawn on demand: sample ``n`` is row ``n`` of
    ``default_rng(seed).random((samples, items))`` (the generator advanced to it), made
    in chunks so that going through the samples in order costs one generator per chunk."""

    CHUNK = 1024

    def __init__(self, seed: int, items: Sequence[RandomItem], defaults: Mapping[str, float]) -> None:
        self.seed, self.items, self.defaults = seed, list(items), dict(defaults)
        self._chunk: tuple[int, np.ndarray] | None = None

    def unit(self, sample: int) -> np.ndarray:
        """The uniform numbers in [0, 1) of one sample, one per item."""
        number, offset = divmod(sample, self.CHUNK)
        if self._chunk is None or self._chunk[0] != number:
            rng = np.random.default_rng(self.seed)
            rng.bit_generator.advance(number * self.CHUNK * len(self.items))
            self._chunk = (number, rng.random((self.CHUNK, len(self.items))))
        return self._chunk[1][offset]

    def __call__(self, sample: int) -> tuple[dict[str, float], dict[str, float]]:
        """(the values, the factors) of one sample."""
        values, factors = {}, {}
        for u, (name, low, high, is_factor) in zip(self.unit(sample), self.items):
            drawn = float(low + (high - low) * u)
            if is_factor:
                factors[name] = drawn
                values[name] = self.defaults[name] * drawn
            else:
                values[name] = drawn
        return values, factors


class Runs(Sequence):
    """The runs of a plan, each made when asked for: a sweep of 10^7 points costs
    the memory of the runs in flight, not of the request."""

    def __init__(self, plan: "Plan") -> None:
        self._plan = plan

    def __len__(self) -> int:
        return len(self._plan)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self._plan.run(i) for i in range(*index.indices(len(self)))]
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError(f"run {index} of a plan of {len(self)}")
        return self._plan.run(index)

    def __iter__(self) -> Iterator[Run]:
        return (self._plan.run(i) for i in range(len(self)))


@dataclass
class Plan:
    """Grid axes (duplicate values dropped) x samples x modes, in that order (the last
    grid axis varies fastest, the mode fastest of all); :attr:`runs` makes each run
    when it is needed, :func:`len` is a product."""

    grid: list[tuple[str, list[object]]]
    modes: list[str]
    samples: int | None
    stop_time: float
    step_size: float
    algorithm: str
    parameter_set: str | None
    columns: list[str]
    duplicates: int = 0
    fixed: dict[str, object] = field(default_factory=dict)
    draws: Draws | None = None
    draw_count: int = 1  # different samples (1 if every drawn value is fixed by LOW = HIGH)
    system: str | None = None  # the system file's digest, part of every key

    def __len__(self) -> int:
        return math.prod(len(values) for _, values in self.grid) * self.draw_count * len(self.modes)

    @property
    def runs(self) -> Runs:
        return Runs(self)

    def locate(self, index: int) -> tuple[tuple[int, ...], int, str]:
        """(grid position, sample, mode) of the run at ``index``."""
        rest, mode = divmod(index, len(self.modes))
        rest, sample = divmod(rest, self.draw_count)
        position = []
        for _, values in reversed(self.grid):
            rest, i = divmod(rest, len(values))
            position.append(i)
        return tuple(reversed(position)), sample, self.modes[mode]

    def run(self, index: int) -> Run:
        """The run at ``index``, made from the index alone."""
        position, sample, mode = self.locate(index)
        point = {name: values[i] for (name, values), i in zip(self.grid, position)}
        values, factors = self.draws(sample) if self.draws is not None else ({}, {})
        parameters = {**self.fixed, **point, **values}
        if mode != DEFAULT_MODE:
            parameters[MODE_PARAMETER] = MODES[mode]
        key = run_key(parameters, mode, self.stop_time, self.step_size, self.algorithm, self.parameter_set,
                      self.system)
        head = {"key": key, "mode": mode, **point, **values}
        head.update({f"factor:{name}": f for name, f in factors.items()})
        if self.samples is not None:
            head["sample"] = sample
        head.update(self.fixed)
        head.update(stop_time=self.stop_time, step_size=self.step_size, algorithm=self.algorithm)
        if self.parameter_set:
            head["parameter_set"] = self.parameter_set
        return Run(key, mode, parameters, head, position, index)

    def heatmap_axes(self) -> tuple[int, int] | None:
        """Indices of the two grid axes of a 2-D grid, else None."""
        varied = [i for i, (_, values) in enumerate(self.grid) if len(values) > 1]
        return (varied[0], varied[1]) if len(varied) == 2 and self.samples is None else None


def _distinct(values: list[object]) -> list[object]:
    """The values without repeats (as the run key tells them apart), first ones kept."""
    seen, kept = set(), []
    for value in values:
        canonical = (type(value).__name__, _canonical(value))
        if canonical not in seen:
            seen.add(canonical)
            kept.append(value)
    return kept


class TypedAxis(Sequence):
    """A range axis typed value by value as it is read (see :func:`_typed_axis`)."""

    def __init__(self, raw: LinearAxis, typed: Callable[[object], object]) -> None:
        self.raw, self._typed = raw, typed

    def __len__(self) -> int:
        return len(self.raw)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self._typed(value) for value in self.raw[index]]
        return self._typed(self.raw[index])


def _typed_axis(info: SystemInfo, name: str, raw: Sequence[object]) -> Sequence[object]:
    """A grid axis as the variable's values, without repeats.  A list is typed whole;
    a START:STOP:COUNT range stays lazy: typing its first, second and last values
    decides for all (a Real takes any float; an Integer needs a whole START and step,
    which those values show, and its bounds are the ends; a Boolean takes no float),
    and its values differ unless START = STOP."""
    def typed(value: object) -> object:
        return info.typed(name, value, "--grid")

    if not isinstance(raw, LinearAxis):
        return _distinct([typed(value) for value in raw])
    for index in sorted({0, min(1, len(raw) - 1), len(raw) - 1}):
        typed(raw[index])
    if raw.start == raw.stop:
        return [typed(raw.start)]
    return TypedAxis(raw, typed)


def plan_runs(info: SystemInfo, spec: SweepSpec | None = None, **options) -> Plan:
    """The runs of the sweep, in order: grid points x samples x modes (a
    :class:`SweepSpec`, or its fields as keyword options); checked whole here, each
    run made only when it is needed (see :class:`Plan`)."""
    spec = SweepSpec.of(spec, **options)
    grid_items, uniform_items, factor_items = list(spec.grid), list(spec.uniform), list(spec.factor)
    fixed, samples, seed = spec.fixed, spec.samples, spec.seed
    stop_time, step_size, algorithm, parameter_set = spec.stop_time, spec.step_size, spec.algorithm, spec.parameter_set
    mode_list = parse_modes(spec.modes)
    if algorithm not in ALGORITHMS:
        raise SweepError(f"unknown algorithm {algorithm!r}: choose one of {', '.join(ALGORITHMS)}")
    if parameter_set is not None and parameter_set not in info.parameter_sets:
        known = ", ".join(sorted(info.parameter_sets)) or "none"
        raise SweepError(f"{info.path}: no parameter set {parameter_set!r} (it has: {known})")
    step = float(step_size) if step_size is not None else (info.step_size if info.step_size is not None else DEFAULT_STEP_SIZE)
    stop = float(stop_time) if stop_time is not None else (info.stop_time if info.stop_time is not None else DEFAULT_STOP_TIME)
    try:
        steps_between(info.start_time, stop, step)
    except MasterError as error:
        raise SweepError(str(error)) from None

    seen: dict[str, str] = {}

    def claim(name: str, option: str) -> None:
        if name in seen:
            raise SweepError(f"{option} {name}: already given by {seen[name]}")
        seen[name] = option

    typed_fixed = {}
    for name, value in fixed.items():
        claim(name, "--set")
        typed_fixed[name] = info.typed(name, value, "--set")
    axes: list[tuple[str, list[object]]] = []
    full = 1  # grid points with repeats
    for name, values in grid_items:
        claim(name, "--grid")
        raw = parse_values(values, f"--grid {name}={values}") if isinstance(values, str) else values
        if not isinstance(raw, LinearAxis):
            raw = list(raw)
        if not len(raw):
            raise SweepError(f"--grid {name}: no values")
        full *= len(raw)
        axes.append((name, _typed_axis(info, name, raw)))
    random_items: list[RandomItem] = [(n, lo, hi, False) for n, lo, hi in uniform_items]
    random_items += [(n, lo, hi, True) for n, lo, hi in factor_items]
    defaults = {}
    for name, low, high, is_factor in random_items:
        option = "--factor" if is_factor else "--uniform"
        claim(name, option)
        if low > high:
            raise SweepError(f"{option} {name}: LOW is above HIGH")
        if is_factor:
            defaults[name] = info.default(name, option)
        elif info.kind(name, option) != "Real":
            raise SweepError(f"{option} {name}: only Real parameters can be drawn")
    if random_items and samples is None:
        raise SweepError("--uniform/--factor need --samples N")
    if samples is not None:
        if samples < 1:
            raise SweepError("--samples must be at least 1")
        if not random_items:
            raise SweepError("--samples needs at least one --uniform or --factor parameter")
    if mode_list != [DEFAULT_MODE]:
        if MODE_PARAMETER in seen:
            raise SweepError(f"--modes sets {MODE_PARAMETER}, which {seen[MODE_PARAMETER]} gives too")
        info.variable(MODE_PARAMETER, "--modes")

    columns = ["key", "mode", *(name for name, _ in axes)]
    columns += [name for name, *_ in random_items]
    columns += [f"factor:{name}" for name, _, _, is_factor in random_items if is_factor]
    columns += (["sample"] if samples is not None else []) + list(typed_fixed)
    columns += ["stop_time", "step_size", "algorithm"] + (["parameter_set"] if parameter_set else [])
    columns += metric_columns() + list(TIMING_COLUMNS)

    draws = Draws(seed, random_items, defaults) if samples is not None else None
    # Samples differ unless every drawn value is pinned (LOW = HIGH): then one is run.
    draw_count = 1 if samples is None or all(low == high for _, low, high, _ in random_items) else samples
    plan = Plan(axes, mode_list, samples, stop, step, algorithm, parameter_set, columns, fixed=typed_fixed,
                draws=draws, draw_count=draw_count, system=info.digest)
    plan.duplicates = full * (samples or 1) * len(mode_list) - len(plan)
    return plan
