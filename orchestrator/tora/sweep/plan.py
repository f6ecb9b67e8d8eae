"""The plan of a sweep: every run, its typed parameters and its key."""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ...fmu_slave import parse_value, read_fmu_description
from ...protocol import ALGORITHMS, MasterError, steps_between
from ...session import split_instance_variable
from ...ssp import load_ssp
from ..constants import DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, MODE_PARAMETER, MODES
from .spec import DEFAULT_MODE, TIMING_COLUMNS, SweepError, SweepSpec, metric_columns, parse_modes, parse_values

__all__ = ["Plan", "Run", "SystemInfo", "plan_runs", "run_key"]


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

    def typed(self, name: str, value: object, option: str) -> object:
        """The value as the FMU variable's type (what the slave would make of it)."""
        variable = self.variable(name, option)
        if variable.type == "Boolean" and isinstance(value, float):
            raise SweepError(f"{option} {name}: Boolean values are true or false, not a range")
        try:
            return parse_value(variable.type, value, f"{option} {name}")
        except MasterError as error:
            raise SweepError(str(error)) from None

    def default(self, name: str, option: str) -> float:
        """The default of a Real parameter: the SSP's binding, else the FMU's start value."""
        variable = self.variable(name, option)
        if variable.type != "Real":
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

    def task(self, stop_time: float, step_size: float, algorithm: str, parameter_set: str | None) -> dict:
        return {
            "key": self.key,
            "parameters": dict(self.parameters),
            "stop_time": stop_time,
            "step_size": step_size,
            "algorithm": algorithm,
            "parameter_set": parameter_set,
        }


@dataclass
class Plan:
    runs: list[Run]
    grid: list[tuple[str, list[object]]]
    modes: list[str]
    samples: int | None
    stop_time: float
    step_size: float
    algorithm: str
    parameter_set: str | None
    columns: list[str]
    duplicates: int = 0

    def heatmap_axes(self) -> tuple[int, int] | None:
        """Indices of the two grid axes of a 2-D grid, else None."""
        varied = [i for i, (_, values) in enumerate(self.grid) if len(values) > 1]
        return (varied[0], varied[1]) if len(varied) == 2 and self.samples is None else None


def plan_runs(info: SystemInfo, spec: SweepSpec | None = None, **options) -> Plan:
    """Every run of the sweep, in order: grid points x samples x modes (a
    :class:`SweepSpec`, or its fields as keyword options)."""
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
    for name, values in grid_items:
        claim(name, "--grid")
        raw = parse_values(values, f"--grid {name}={values}") if isinstance(values, str) else list(values)
        if not raw:
            raise SweepError(f"--grid {name}: no values")
        axes.append((name, [info.typed(name, value, "--grid") for value in raw]))
    random_items = [(n, lo, hi, False) for n, lo, hi in uniform_items] + [(n, lo, hi, True) for n, lo, hi in factor_items]
    defaults = {}
    for name, low, high, is_factor in random_items:
        option = "--factor" if is_factor else "--uniform"
        claim(name, option)
        if low > high:
            raise SweepError(f"{option} {name}: LOW is above HIGH")
        if is_factor:
            defaults[name] = info.default(name, option)
        elif info.variable(name, option).type != "Real":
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

    # Random draws: one (samples x parameters) matrix of uniform numbers from the seed.
    draws: list[tuple[dict[str, float], dict[str, float]]] = [({}, {})]
    if samples is not None:
        rng = np.random.default_rng(seed)
        unit = rng.random((samples, len(random_items)))
        draws = []
        for row in unit:
            values, factors = {}, {}
            for u, (name, low, high, is_factor) in zip(row, random_items):
                drawn = float(low + (high - low) * u)
                if is_factor:
                    factors[name] = drawn
                    values[name] = defaults[name] * drawn
                else:
                    values[name] = drawn
            draws.append((values, factors))

    columns = ["key", "mode", *(name for name, _ in axes)]
    columns += [name for name, *_ in random_items]
    columns += [f"factor:{name}" for name, _, _, is_factor in random_items if is_factor]
    columns += (["sample"] if samples is not None else []) + list(typed_fixed)
    columns += ["stop_time", "step_size", "algorithm"] + (["parameter_set"] if parameter_set else [])
    columns += metric_columns() + list(TIMING_COLUMNS)

    runs: list[Run] = []
    keys: set[str] = set()
    duplicates = 0
    for position in itertools.product(*(range(len(values)) for _, values in axes)):
        point = {name: values[i] for (name, values), i in zip(axes, position)}
        for sample, (values, factors) in enumerate(draws):
            for mode in mode_list:
                parameters = {**typed_fixed, **point, **values}
                if mode != DEFAULT_MODE:
                    parameters[MODE_PARAMETER] = MODES[mode]
                key = run_key(parameters, mode, stop, step, algorithm, parameter_set, info.digest)
                if key in keys:
                    duplicates += 1
                    continue
                keys.add(key)
                head = {"key": key, "mode": mode, **point, **values}
                head.update({f"factor:{name}": f for name, f in factors.items()})
                if samples is not None:
                    head["sample"] = sample
                head.update(typed_fixed)
                head.update(stop_time=stop, step_size=step, algorithm=algorithm)
                if parameter_set:
                    head["parameter_set"] = parameter_set
                runs.append(Run(key, mode, parameters, head, tuple(position)))
    return Plan(runs, axes, mode_list, samples, stop, step, algorithm, parameter_set, columns, duplicates)
