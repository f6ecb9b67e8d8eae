"""What a sweep is: its options as one :class:`SweepSpec`, the parsing of the
command-line forms, the output's names and its metric columns."""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

from ...literals import parse_integer, parse_real
from ...protocol import MasterError
from ..constants import AXES, MODES

__all__ = [
    "AXIS_METRICS",
    "LinearAxis",
    "DEFAULT_RUN_TIMEOUT",
    "LOCK_FILE",
    "DEFAULT_METRIC",
    "DEFAULT_MODE",
    "SweepError",
    "SweepSpec",
    "metric_columns",
    "numeric_columns",
    "parse_range",
    "parse_values",
]

#: What axis_metrics reports per axis, in table order.
AXIS_METRICS = (
    "rms_own_slots",
    "rms_whole_run",
    "max_slot_end_error",
    "acceleration_rms",
    "acceleration_median_abs",
    "slots",
    "adaptive_cycles",
)
#: The metrics that also get a mean over the three axes.
MEAN_METRICS = AXIS_METRICS[:5]
DEFAULT_METRIC = "mean_max_slot_end_error"
#: The mode of a sweep without --modes: no override of MODE_PARAMETER.
DEFAULT_MODE = "default"
DEFAULT_OUT = Path("results/sweep")
JOURNAL = "runs.jsonl"
CSV_FILE = "sweep.csv"
PARQUET_FILE = "sweep.parquet"
#: Held (flock) while a sweep writes its output folder: a second sweep there is refused.
LOCK_FILE = ".sweep.lock"
#: Seconds a single run may execute on its worker before it counts as hung.
DEFAULT_RUN_TIMEOUT = 600.0
#: Columns a worker fills in (everything else in a row comes from the plan).
TIMING_COLUMNS = ("wall_time", "sim_wall_time", "worker", "status")


class SweepError(MasterError):
    """A sweep that cannot be planned as given; one line, exit 2."""


def metric_columns() -> list[str]:
    """The metric columns of a row: q1_rms_own_slots ... q3_adaptive_cycles, mean_*."""
    columns = [f"q{axis}_{name}" for axis in AXES for name in AXIS_METRICS]
    return columns + [f"mean_{name}" for name in MEAN_METRICS]


def numeric_columns() -> list[str]:
    """What --metric may name."""
    return metric_columns() + ["wall_time", "sim_wall_time"]




@dataclass(frozen=True)
class SweepSpec:
    """The runs of a sweep: grid axes x random samples x modes, and the experiment.

    ``grid`` maps names to a list of values or to the text of ``--grid``
    (``"START:STOP:COUNT"`` or ``"a,b,c"``); ``uniform``/``factor`` map names to
    (LOW, HIGH); mappings and sequences of pairs/triples are both accepted and kept
    as tuples.  ``fixed`` values hold for every run; ``modes`` is ``"adaptive,non_adaptive"``
    or a list of mode names (None: no override).  Stop time and step default to the
    system file's, then to the project's.
    """

    grid: Sequence[tuple[str, object]] = ()
    uniform: Sequence[tuple[str, float, float]] = ()
    factor: Sequence[tuple[str, float, float]] = ()
    samples: int | None = None
    seed: int = 0
    fixed: Mapping[str, object] = field(default_factory=dict)
    modes: str | Sequence[str] | None = None
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str = "gauss-seidel"
    parameter_set: str | None = None

    def __post_init__(self) -> None:
        def items(value, ranged: bool):
            if isinstance(value, Mapping):
                return tuple((name, *bounds) if ranged else (name, bounds) for name, bounds in value.items())
            return tuple(tuple(item) for item in value)

        object.__setattr__(self, "grid", items(self.grid, False))
        object.__setattr__(self, "uniform", items(self.uniform, True))
        object.__setattr__(self, "factor", items(self.factor, True))
        object.__setattr__(self, "fixed", dict(self.fixed or {}))

    @classmethod
    def of(cls, spec: "SweepSpec | None" = None, **options) -> "SweepSpec":
        """``spec`` as given, or one made from keyword options (not both)."""
        if spec is not None and options:
            raise TypeError(f"give a SweepSpec or keyword options, not both ({', '.join(options)})")
        return spec if spec is not None else cls(**options)


def split_assignment(text: str, option: str) -> tuple[str, str]:
    name, equals, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not equals or not name or not value:
        raise SweepError(f"{option} {text!r}: expected INSTANCE.VARIABLE=...")
    return name, value


def _number(text: str, what: str) -> float:
    try:
        value = parse_real(text, what)
    except MasterError as error:
        raise SweepError(str(error)) from None
    if not math.isfinite(value):
        raise SweepError(f"{what}: {text!r} is not a finite number")
    return value


class LinearAxis(SequenceABC):
    """COUNT evenly spaced floats from START to STOP, both included, exactly as
    ``numpy.linspace`` gives them, each computed when asked for: ``--grid
    NAME=0:1:10000000`` costs no memory."""

    def __init__(self, start: float, stop: float, count: int) -> None:
        self.start, self.stop, self.count = float(start), float(stop), int(count)
        self._div = self.count - 1
        self._step = (self.stop - self.start) / self._div if self._div > 0 else math.nan

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self.count))]
        index = operator.index(index)
        if index < 0:
            index += self.count
        if not 0 <= index < self.count:
            raise IndexError(f"value {index} of {self.count}")
        if self._div > 0 and index == self._div:
            return self.stop  # linspace sets the last value to STOP exactly
        if self._div <= 0:
            return self.start
        if self._step == 0:  # denormal spacing: linspace scales by the fraction instead
            return index / self._div * (self.stop - self.start) + self.start
        return index * self._step + self.start

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LinearAxis):
            return (self.start, self.stop, self.count) == (other.start, other.stop, other.count)
        if isinstance(other, SequenceABC) and not isinstance(other, str):
            return len(other) == self.count and all(a == b for a, b in zip(self, other))
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # equal to lists, which are not hashable

    def __repr__(self) -> str:
        return f"LinearAxis({self.start!r}, {self.stop!r}, {self.count})"


def parse_values(text: str, label: str | None = None) -> Sequence[object]:
    """'START:STOP:COUNT' -> COUNT floats from START to STOP inclusive (a
    :class:`LinearAxis`, each value made when asked for); 'a,b,c' -> the
    strings a, b, c (typed later by the FMU variable); a single value -> [value].
    ``label`` starts error messages (default: the text)."""
    label = label or repr(text)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise SweepError(f"{label}: expected START:STOP:COUNT")
        start, stop = _number(parts[0], label), _number(parts[1], label)
        try:
            count = parse_integer(parts[2], label)
        except MasterError:
            raise SweepError(f"{label}: COUNT {parts[2]!r} is not a whole number") from None
        if count < 1:
            raise SweepError(f"{label}: COUNT must be at least 1")
        if count == 1 and start != stop:
            raise SweepError(f"{label}: one value cannot span {start:g} to {stop:g}")
        return LinearAxis(start, stop, count)
    values = [part.strip() for part in text.split(",")]
    if any(not value for value in values):
        raise SweepError(f"{label}: empty value in the list")
    return values


def parse_range(text: str, option: str) -> tuple[str, float, float]:
    """'NAME=LOW:HIGH' -> (NAME, LOW, HIGH)."""
    name, value = split_assignment(text, option)
    parts = value.split(":")
    if len(parts) != 2:
        raise SweepError(f"{option} {text!r}: expected INSTANCE.VARIABLE=LOW:HIGH")
    low, high = (_number(part, f"{option} {name}") for part in parts)
    if low > high:
        raise SweepError(f"{option} {text!r}: LOW is above HIGH")
    return name, low, high


def parse_modes(text: str | Sequence[str] | None) -> list[str]:
    if text is None:
        return [DEFAULT_MODE]
    names = text.split(",") if isinstance(text, str) else list(text)
    modes = []
    for name in names:
        mode = name.strip().replace("-", "_")
        if mode not in MODES:
            raise SweepError(f"--modes: unknown mode {name!r} (choose from {', '.join(MODES)})")
        if mode not in modes:
            modes.append(mode)
    if not modes:
        raise SweepError("--modes: no mode given")
    return modes
