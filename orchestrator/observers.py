"""Observers: what happens to the values after every step (libcosim's observer role).

* :class:`CsvWriter` (in :mod:`orchestrator.csvfile`) streams rows in the FMI
  cross-check layout of ``fmpy.util.write_csv`` and only ever writes whole lines;
* :class:`Recorder` keeps rows in memory (optionally decimated) for a DataFrame;
* :class:`ProgressBar` draws a bar on a terminal.
"""

from __future__ import annotations

import signal
import sys
import time as clock
from typing import IO, Sequence

import numpy as np

from .csvfile import CsvWriter
from .stopping import STOP_SIGNALS, STOP_SIGNALS_RECEIVED, UNANSWERED_STOPS, SignalScope, StopAtOnce

__all__ = ["CsvWriter", "MultiProgress", "ProgressBar", "Recorder", "StepCounter", "StopAtOnce", "StopOnSignal"]


class Recorder:
    """Keeps every ``decimation``-th row (the first and the last always) in memory."""

    def __init__(self, decimation: int = 1) -> None:
        if decimation < 1:
            raise ValueError("decimation must be >= 1")
        self.decimation = decimation
        self.columns: list[str] = []
        self._rows: np.ndarray | None = None
        self._count = 0
        self._last_step = -1

    def started(self, columns: Sequence[str], types: Sequence[str], time: float, values: np.ndarray, total_steps: int) -> None:
        self.columns = ["time", *columns]
        self.types = ["Real", *types]
        self._total_steps = total_steps
        capacity = total_steps // self.decimation + 2
        self._rows = np.empty((capacity, len(self.columns)))
        self._count = 0
        self._store(0, time, values)

    def _store(self, step: int, time: float, values: np.ndarray) -> None:
        row = self._rows[self._count]
        row[0] = time
        row[1:] = values
        self._count += 1
        self._last_step = step

    def stepped(self, step: int, time: float, values: np.ndarray) -> None:
        if step % self.decimation == 0 or step == self._total_steps:
            self._store(step, time, values)

    def stepped_rows(self, steps: np.ndarray, times: np.ndarray, rows: np.ndarray) -> None:
        """Many steps at once (the master's C kernel hands over a chunk): the same rows
        as :meth:`stepped` one by one would keep."""
        if self.decimation > 1:
            keep = (steps % self.decimation == 0) | (steps == self._total_steps)
            steps, times, rows = steps[keep], times[keep], rows[keep]
        count = len(steps)
        if count:
            block = self._rows[self._count:self._count + count]
            block[:, 0] = times
            block[:, 1:] = rows
            self._count += count
            self._last_step = int(steps[-1])

    def finished(self, error: BaseException | None) -> None:
        pass

    @property
    def array(self) -> np.ndarray:
        return self._rows[: self._count]

    def to_columns(self) -> dict[str, np.ndarray]:
        """The recorded rows as column name -> array (Integer/Boolean columns as int64),
        for callers that do not need pandas (importing it costs a third of a second)."""
        array = self.array
        return {name: array[:, index] if kind == "Real" else array[:, index].astype("int64")
                for index, (name, kind) in enumerate(zip(self.columns, self.types))}

    def to_dataframe(self):
        """The recorded rows as a pandas DataFrame; Integer/Boolean columns as int."""
        import pandas as pd

        frame = pd.DataFrame(self.array, columns=self.columns)
        for name, kind in zip(self.columns, self.types):
            if kind != "Real":
                frame[name] = frame[name].astype("int64")
        return frame


class ProgressBar:
    """A one-line bar on a terminal (stderr), redrawn at most ten times a second."""

    wants_values = False  # the master may skip outputs nobody reads

    def __init__(self, stream: IO[str] | None = None, label: str = "", width: int = 30) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.label = label
        self.width = width
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()

    def started(self, columns, types, time: float, values, total_steps: int) -> None:
        self.total = max(total_steps, 1)
        self.began = clock.monotonic()
        self._next_draw = 0.0
        self._draw(0)

    def stepped(self, step: int, time: float, values) -> None:
        if self.enabled and clock.monotonic() >= self._next_draw:
            self._draw(step)

    def _draw(self, step: int) -> None:
        if not self.enabled:
            return
        now = clock.monotonic()
        self._next_draw = now + 0.1
        done = step / self.total
        filled = int(done * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = now - self.began
        eta = elapsed / done - elapsed if done > 0 else 0.0
        self.stream.write(f"\r{self.label}[{bar}] {100 * done:5.1f}%  {elapsed:5.1f}s elapsed, {eta:5.1f}s left ")
        self.stream.flush()

    def finished(self, error: BaseException | None) -> None:
        if self.enabled:
            if error is None:
                self._draw(self.total)
            self.stream.write("\n")
            self.stream.flush()


class StepCounter:
    """Publishes the step count to ``counters[index]`` (a multiprocessing Array), so
    another process can draw the progress of a run in a worker."""

    wants_values = False  # the master may skip outputs nobody reads

    def __init__(self, counters, index: int, every: int = 100) -> None:
        self.counters = counters
        self.index = index
        self.every = every

    def started(self, columns, types, time: float, values, total_steps: int) -> None:
        if self.counters is not None:
            self.counters[self.index] = 0

    def stepped(self, step: int, time: float, values) -> None:
        if step % self.every == 0 and self.counters is not None:
            self.counters[self.index] = step

    def finished(self, error: BaseException | None) -> None:
        pass


class MultiProgress:
    """One terminal line with a bar per named run (steps done of ``total``)."""

    def __init__(self, names, total: int, stream: IO[str] | None = None, width: int = 20) -> None:
        self.names = list(names)
        self.total = max(total, 1)
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.began = clock.monotonic()

    def draw(self, steps: dict) -> None:
        if not self.enabled:
            return
        parts = []
        for name in self.names:
            done = min(steps.get(name, 0) / self.total, 1.0)
            filled = int(done * self.width)
            parts.append(f"{name} [{'#' * filled}{'-' * (self.width - filled)}] {100 * done:3.0f}%")
        elapsed = clock.monotonic() - self.began
        self.stream.write("\r" + "  ".join(parts) + f"  {elapsed:5.1f}s ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.draw({name: self.total for name in self.names})
            self.stream.write("\n")
            self.stream.flush()


class StopOnSignal(SignalScope):
    """Turns Ctrl-C (SIGINT), SIGTERM and SIGHUP into a clean stop between two steps.

    The default KeyboardInterrupt would mostly land inside an FMU's own Python code,
    which pythonfmu reports as fmi2Fatal.  While this guard is active (``with``), the
    signal only sets a flag; the next ``stepped`` raises KeyboardInterrupt in the
    master, whose observers then flush the rows so far.  A second Ctrl-C interrupts
    at once.
    """

    wants_values = False  # the master may skip outputs nobody reads

    SIGNALS = STOP_SIGNALS

    def __init__(self) -> None:
        super().__init__()
        self.received: int | None = None

    def _handle(self, number, frame) -> None:
        STOP_SIGNALS_RECEIVED.append(number)
        if self.received is not None:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            raise KeyboardInterrupt
        self.received = number

    def started(self, columns, types, time: float, values, total_steps: int) -> None:
        pass

    def stepped(self, step: int, time: float, values) -> None:
        if self.received is not None:
            raise KeyboardInterrupt(f"stopped by signal {signal.Signals(self.received).name} at t = {time:g} s")

    def finished(self, error: BaseException | None) -> None:
        pass

    def __enter__(self):
        if UNANSWERED_STOPS:  # a stop before this run that library code swallowed: the run stops at once
            self.received = UNANSWERED_STOPS[0]
            UNANSWERED_STOPS.clear()
        return super().__enter__()

    def __exit__(self, exc_type, *rest) -> None:
        """A signal after the last step (while the FMUs end, the output is closed) still
        stops: KeyboardInterrupt when the block ends without an exception of its own."""
        super().__exit__(exc_type, *rest)
        if exc_type is None:
            self.raise_if_received()

    def raise_if_received(self) -> None:
        """KeyboardInterrupt if a signal came after the last step (nothing checked it)."""
        if self.received is not None:
            raise KeyboardInterrupt(f"stopped by signal {signal.Signals(self.received).name}")
