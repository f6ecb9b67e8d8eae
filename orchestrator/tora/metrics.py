"""Tracking metrics of a TORA closed-loop result, computed from its columns.

Result rows follow docs/design.md ("Which cycle a row belongs to"): the row at t_{k+1} holds the plant's outputs
at t_{k+1} and the controller's outputs of cycle k (computed at t_k).  So the cycle
table pairs row k's plant columns (the measurement the controller used) with row
k+1's controller columns (what it made of it), and the plant's acceleration in row
k+1 is the response realized by cycle k's torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import AXES

__all__ = [
    "CycleTable",
    "TrackingObserver",
    "axis_metrics",
    "contraction_metrics",
    "cycle_table",
    "error_extremes",
    "rms",
    "slot_ends",
    "slot_starts",
    "torque_metrics",
    "tracking_rms",
]


@dataclass
class CycleTable:
    """One entry per control cycle k = 0..N-1, all arrays of length N."""

    time: np.ndarray
    q: dict[int, np.ndarray]
    qN: dict[int, np.ndarray]
    realized: dict[int, np.ndarray]
    active_axis: np.ndarray
    adaptivity_on: np.ndarray
    ddq_des: np.ndarray
    Q1: np.ndarray
    #: Optional controller outputs (None when the result has no such column).
    ddq_deformed: np.ndarray | None = None
    contraction: np.ndarray | None = None

    def error(self, axis: int) -> np.ndarray:
        """e_i(t_k) = qN_i(t_k) - q_i(t_k)."""
        return self.qN[axis] - self.q[axis]


def cycle_table(frame, controller: str = "controller", plant: str = "plant") -> CycleTable:
    """Align a result (a DataFrame, or a mapping of column name to array such as
    :meth:`Recorder.to_columns`) into control cycles (see the module docstring)."""
    def column(instance: str, name: str) -> np.ndarray:
        key = f"{instance}.{name}"
        if key not in frame:
            raise KeyError(f"result has no column {key!r}")
        return np.asarray(frame[key], dtype=float)

    def optional(name: str) -> np.ndarray | None:
        key = f"{controller}.{name}"
        return np.asarray(frame[key], dtype=float)[1:] if key in frame else None

    time = np.asarray(frame["time"], dtype=float)[:-1]
    return CycleTable(
        time=time,
        q={i: column(plant, f"q{i}")[:-1] for i in AXES},
        qN={i: column(controller, f"qN{i}")[1:] for i in AXES},
        realized={i: column(plant, f"ddq{i}")[1:] for i in AXES},
        active_axis=column(controller, "active_axis")[1:].astype(int),
        adaptivity_on=column(controller, "adaptivity_on")[1:].astype(bool),
        ddq_des=column(controller, "ddq_des")[1:],
        Q1=column(controller, "Q1")[1:],
        ddq_deformed=optional("ddq_deformed"),
        contraction=optional("contraction"),
    )


def rms(values: np.ndarray) -> float:
    """Root mean square; NaN for an empty selection."""
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values * values))) if values.size else float("nan")


def tracking_rms(frame, controller: str = "controller", plant: str = "plant") -> dict[int, float]:
    """RMS of qN_i - q_i over all cycles of the run, per axis."""
    table = cycle_table(frame, controller, plant)
    return {i: rms(table.error(i)) for i in AXES}


def slot_ends(own: np.ndarray) -> np.ndarray:
    """Indices of the last cycle of every run of True in ``own`` (a slot cut off by
    the end of the run counts as ending there)."""
    own = np.asarray(own, dtype=bool)
    if not own.size:
        return np.zeros(0, dtype=int)
    following = np.append(own[1:], False)
    return np.flatnonzero(own & ~following)


def slot_starts(own: np.ndarray) -> np.ndarray:
    """Indices of the first cycle of every run of True in ``own``."""
    own = np.asarray(own, dtype=bool)
    if not own.size:
        return np.zeros(0, dtype=int)
    preceding = np.insert(own[:-1], 0, False)
    return np.flatnonzero(own & ~preceding)


def torque_metrics(table: CycleTable) -> dict[str, float]:
    """Peak |Q1| and RMS Q1 over the run [N m]."""
    return {"peak_abs": float(np.max(np.abs(table.Q1))) if table.Q1.size else float("nan"), "rms": rms(table.Q1)}


def error_extremes(table: CycleTable, axis: int) -> dict[str, float]:
    """The median |e_i| at the ends of axis i's slots and the largest |e_i| of the run."""
    error = np.abs(table.error(axis))
    ends = slot_ends(table.active_axis == axis)
    return {
        "median_slot_end_error": float(np.median(error[ends])) if ends.size else float("nan"),
        "max_abs_error": float(np.max(error)) if error.size else float("nan"),
    }


def contraction_metrics(table: CycleTable, axis: int) -> dict[str, float]:
    """The controller's contraction estimate over the axis's cycles where it is given
    (non-zero): its median, and the share of those cycles where it is negative (the
    iteration alternates from cycle to cycle, the precursor of instability)."""
    if table.contraction is None:
        return {"contraction_median": float("nan"), "alternating_share": float("nan"), "contraction_cycles": 0}
    given = (table.active_axis == axis) & (table.contraction != 0.0)
    values = table.contraction[given]
    return {
        "contraction_median": float(np.median(values)) if values.size else float("nan"),
        "alternating_share": float(np.mean(values < 0.0)) if values.size else float("nan"),
        "contraction_cycles": int(values.size),
    }


def axis_metrics(table: CycleTable, axis: int, adaptive_steps: np.ndarray | None = None) -> dict[str, float]:
    """The per-axis figures of merit of the reproduction.

    * ``rms_own_slots``: RMS of e_i over the cycles where axis i is controlled;
    * ``rms_whole_run``: RMS of e_i over all cycles;
    * ``max_slot_end_error``: max |e_i| at the last cycle of each of axis i's slots;
    * ``acceleration_rms``: RMS of (realized - desired) acceleration of axis i over
      the cycles where it is controlled and adaptivity is on; ``adaptive_steps``
      gives those cycles explicitly (for a non-adaptive run: the adaptive run's);
    * ``acceleration_median_abs``: the median of |realized - desired| over the same
      cycles, which the few large transients at each slot start do not dominate.
    """
    error = table.error(axis)
    own = table.active_axis == axis
    steps = own & (table.adaptivity_on if adaptive_steps is None else np.asarray(adaptive_steps, dtype=bool))
    ends = slot_ends(own)
    mismatch = table.realized[axis][steps] - table.ddq_des[steps]
    return {
        "rms_own_slots": rms(error[own]),
        "rms_whole_run": rms(error),
        "max_slot_end_error": float(np.max(np.abs(error[ends]))) if ends.size else float("nan"),
        "acceleration_rms": rms(mismatch),
        "acceleration_median_abs": float(np.median(np.abs(mismatch))) if mismatch.size else float("nan"),
        "slots": int(ends.size),
        "adaptive_cycles": int(np.count_nonzero(steps)),
    }


class TrackingObserver:
    """The RMS tracking errors of :func:`tracking_rms` and the errors at slot ends,
    accumulated while the run goes, so a long run needs no result in memory.
    Inactive when the columns are missing; slot ends need ``controller.active_axis``."""

    def __init__(self, controller: str = "controller", plant: str = "plant") -> None:
        self.controller, self.plant = controller, plant
        self.active = False
        self.steps = 0
        self.last_time = float("nan")
        self._axis_index: int | None = None

    def started(self, columns, types, time, values, total_steps) -> None:
        names = list(columns)
        wanted = [f"{self.controller}.qN{i}" for i in AXES] + [f"{self.plant}.q{i}" for i in AXES]
        self.active = all(name in names for name in wanted)
        self.first_time = self.last_time = time
        if self.active:
            self._nominal = np.array([names.index(f"{self.controller}.qN{i}") for i in AXES])
            self._measured = np.array([names.index(f"{self.plant}.q{i}") for i in AXES])
            self._previous = values[self._measured].copy()  # q(t_0)
            self._squares = np.zeros(len(AXES))
            axis_name = f"{self.controller}.active_axis"
            self._axis_index = names.index(axis_name) if axis_name in names else None
            self._slot_axis: int | None = None  # axis of the last cycle
            self._slot_error = np.zeros(len(AXES))  # its errors
            self._ends: dict[int, list[float]] = {axis: [0.0, 0.0, 0] for axis in AXES}  # max, last, count

    def stepped(self, step, time, values) -> None:
        self.steps = step
        self.last_time = time
        if self.active:
            error = values[self._nominal] - self._previous  # qN(t_k) from this row, q(t_k) from the last
            self._squares += error * error
            self._previous = values[self._measured].copy()
            if self._axis_index is not None:
                axis = int(values[self._axis_index])
                if self._slot_axis is not None and axis != self._slot_axis:
                    self._record_end(self._slot_axis, self._slot_error)
                self._slot_axis = axis
                self._slot_error = error

    def _record_end(self, axis: int, error: np.ndarray) -> None:
        if axis not in self._ends:
            return
        value = abs(float(error[axis - 1]))
        ends = self._ends[axis]
        ends[0], ends[1], ends[2] = max(ends[0], value), value, ends[2] + 1

    def finished(self, error) -> None:
        pass

    def rms(self) -> dict[int, float] | None:
        if not self.active or self.steps == 0:
            return None
        return {axis: float(np.sqrt(value / self.steps)) for axis, value in zip(AXES, self._squares)}

    def slot_end_errors(self) -> dict[int, dict[str, float]] | None:
        """Per axis: max and last |e_i| at the end of its slots (the slot the run ends
        in counts as ending there) and the number of slots; None without active_axis."""
        if not self.active or self.steps == 0 or self._axis_index is None:
            return None
        ends = {axis: list(values) for axis, values in self._ends.items()}
        axis = self._slot_axis
        if axis in ends:
            value = abs(float(self._slot_error[axis - 1]))
            ends[axis] = [max(ends[axis][0], value), value, ends[axis][2] + 1]
        return {axis: {"max": v[0], "last": v[1], "slots": int(v[2])} for axis, v in ends.items() if v[2]}
