"""Stop signals between runs: what a command has received, and handlers that stop at once.

The handlers that stop a run between two steps are :class:`orchestrator.observers.StopOnSignal`
(an observer); this module has what needs no numpy, so the command line can import it
while it starts.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator

__all__ = [
    "STOP_SIGNALS", "STOP_SIGNALS_RECEIVED", "UNANSWERED_STOPS", "SignalScope", "StopAtOnce", "in_main_thread",
    "quiet_finalizers", "quiet_swallowed_stops", "signals_deferred",
]

#: Ctrl-C, SIGTERM and SIGHUP: each stops a command cleanly (exit 130 on the command line).
STOP_SIGNALS: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()))

#: The stop signals this process received while a handler of StopOnSignal, StopAtOnce or
#: the command line was in place, in order.  A KeyboardInterrupt raised inside a C
#: extension's import (numpy's) or an FMU can surface as another error; a command that
#: finds a signal here reports an interruption instead.
STOP_SIGNALS_RECEIVED: list[int] = []

#: Stop signals that a handler answered with a KeyboardInterrupt which library code may
#: have swallowed: raised inside a weakref callback (importlib's module locks) it is only
#: reported as unraisable, and raised inside a C extension's own imports it can vanish
#: without a trace (both seen when SIGHUP met the command line while it imported its modules).
#: The next StopOnSignal takes such a stop over, so that its run stops at the first step.
UNANSWERED_STOPS: list[int] = []


def quiet_finalizers() -> None:
    """After a stop signal: errors of objects being finalized are not reported.  A signal
    can land inside a library's half-done write (zipfile's entry being closed); the objects
    it leaves complain when they are freed, with the interrupted work's frames or at
    shutdown ("Exception ignored in ZipFile.__del__"), after the command's one line that
    says what it left."""
    sys.unraisablehook = _ignore_unraisable


def _ignore_unraisable(unraisable: object) -> None:
    """sys.unraisablehook of a stopped process: finalizer errors stay quiet."""


@contextmanager
def quiet_swallowed_stops() -> Iterator[None]:
    """While the block runs, a KeyboardInterrupt of a stop signal that lands where Python
    can only report it (a weakref callback, a finalizer) prints no traceback: the stop is
    in :data:`UNANSWERED_STOPS` and ends the work all the same.  Other unraisable errors
    are reported as before."""
    previous = sys.unraisablehook

    def hook(unraisable) -> None:
        if not (issubclass(unraisable.exc_type, KeyboardInterrupt) and STOP_SIGNALS_RECEIVED):
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        if sys.unraisablehook is hook:
            sys.unraisablehook = previous


def in_main_thread() -> bool:
    """Whether signal handlers can be installed here (Python allows it in the main thread only)."""
    return threading.current_thread() is threading.main_thread()


class SignalScope:
    """While active (``with``), ``_handle`` handles the stop signals; the handlers before
    are restored after.  Outside the main thread it does nothing (Python allows signal
    handlers there only), so the guarded code simply runs unguarded."""

    SIGNALS: tuple[int, ...] = STOP_SIGNALS

    def __init__(self) -> None:
        self._previous: dict = {}

    def __enter__(self):
        if not in_main_thread():
            return self
        for number in self.SIGNALS:
            self._previous[number] = signal.signal(number, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()

    def _handle(self, number, frame) -> None:
        raise NotImplementedError


class StopAtOnce(SignalScope):
    """Between runs (reading results, computing metrics, drawing figures) a stop signal
    raises KeyboardInterrupt at once (``with``), whoever handled it before: no FMU code
    runs there that could take the exception for fmi2Fatal, and a flag would only be
    looked at when a next run steps.  The handlers before are restored after."""

    @staticmethod
    def _handle(number, frame) -> None:
        STOP_SIGNALS_RECEIVED.append(number)
        raise KeyboardInterrupt(f"stopped by signal {signal.Signals(number).name}")


@contextmanager
def signals_deferred() -> Iterator[None]:
    """The stop signals wait until the block is done, then take effect with the handlers
    from before (a clean-up stopped half-way would leave half a folder; one that ignored
    them would lose the stop).  Only the main thread can do this."""
    if not in_main_thread():
        yield
        return
    caught: list[int] = []
    previous = {number: signal.signal(number, lambda number, frame: caught.append(number)) for number in STOP_SIGNALS}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
        if caught:
            signal.raise_signal(caught[0])
