"""A stop signal is never lost: not after a run's last step, not while a clean-up waits
for it to pass, not when library code swallows the KeyboardInterrupt it raised (each
seen as a `tora-cosim run` that got SIGHUP and still exited 0; the places where Python and
its library swallow one: tests/reliability/test_reliability_cli.py)."""

from __future__ import annotations

import os
import signal
import sys
import weakref

import pytest

from orchestrator import archives
from orchestrator.observers import StopOnSignal
from orchestrator.stopping import STOP_SIGNALS_RECEIVED, UNANSWERED_STOPS, quiet_swallowed_stops, signals_deferred
from tests.cli_runs import cli_streams


@pytest.fixture
def recorded(monkeypatch):
    """The SIGHUPs that reach the handler in place before the code under test."""
    calls: list[int] = []
    previous = signal.signal(signal.SIGHUP, lambda number, frame: calls.append(number))
    yield calls
    signal.signal(signal.SIGHUP, previous)


def test_a_signal_after_the_last_step_stops_when_the_guard_ends():
    with pytest.raises(KeyboardInterrupt, match="SIGHUP"):
        with StopOnSignal():
            signal.raise_signal(signal.SIGHUP)  # no step follows that would look at the flag


def test_the_blocks_own_exception_is_not_replaced_by_the_stop():
    with pytest.raises(ZeroDivisionError):
        with StopOnSignal():
            signal.raise_signal(signal.SIGHUP)
            raise ZeroDivisionError


def test_a_deferred_signal_reaches_the_handler_from_before_once_the_block_ends(recorded):
    with signals_deferred():
        signal.raise_signal(signal.SIGHUP)
        assert recorded == []
    assert recorded == [signal.SIGHUP]


def test_a_signal_while_extracted_fmus_are_removed_is_not_lost(recorded, tmp_path, monkeypatch):
    folder = tmp_path / "orchestrator-fmu-x"
    folder.mkdir()
    monkeypatch.setattr(archives, "_EXTRACTED", {"digest": (folder, os.getpid())})
    removing = archives.shutil.rmtree

    def remove_and_get_a_signal(path, *args, **kwargs):
        signal.raise_signal(signal.SIGHUP)
        removing(path, *args, **kwargs)

    monkeypatch.setattr(archives.shutil, "rmtree", remove_and_get_a_signal)
    archives.remove_extracted()
    assert not folder.exists() and recorded == [signal.SIGHUP]


def test_a_stop_that_library_code_swallowed_still_ends_the_command_interrupted(tmp_path, capsys, monkeypatch):
    import orchestrator.tora.run as run_module

    def swallowing(*args, **kwargs):
        try:
            signal.raise_signal(signal.SIGHUP)  # the command line's handler raises KeyboardInterrupt here
        except KeyboardInterrupt as interruption:  # e.g. numpy's import makes it an ImportError,
            error = ImportError(str(interruption))  # and a library's fallback takes that for "not installed"
        assert isinstance(error, ImportError)
        return "the run's summary"

    monkeypatch.setattr(run_module, "run_and_summarize", swallowing)
    code, _, err = cli_streams(["run", "--output", str(tmp_path / "r.csv")], capsys)
    assert code == 130 and err.splitlines() == [err] and "interrupted (stopped by signal SIGHUP)" in err


@pytest.fixture
def unanswered():
    """A stop the command line's handler answered with a KeyboardInterrupt that was swallowed."""
    STOP_SIGNALS_RECEIVED.append(signal.SIGHUP)
    UNANSWERED_STOPS.append(signal.SIGHUP)
    yield
    STOP_SIGNALS_RECEIVED.clear()
    UNANSWERED_STOPS.clear()


def test_the_next_run_takes_a_swallowed_stop_over_and_stops_at_its_first_step(unanswered):
    with pytest.raises(KeyboardInterrupt, match="SIGHUP at t = 0.001 s"):
        with StopOnSignal() as guard:
            guard.stepped(1, 0.001, None)
    assert UNANSWERED_STOPS == []  # taken over once: a later run is not stopped for it again
    with StopOnSignal() as later:
        later.stepped(1, 0.001, None)


def test_a_swallowed_stop_in_a_weakref_callback_prints_no_traceback(unanswered, monkeypatch):
    reported = []
    monkeypatch.setattr(sys, "unraisablehook", lambda unraisable: reported.append(unraisable.exc_type))

    class Thing:
        pass

    def stopped(reference):
        raise KeyboardInterrupt("stopped by signal SIGHUP")

    def fails(reference):
        raise ValueError("a real error in a callback")

    before = sys.unraisablehook
    with quiet_swallowed_stops():
        things = [Thing(), Thing()]
        references = [weakref.ref(things[0], stopped), weakref.ref(things[1], fails)]
        things.clear()
    assert [reference() for reference in references] == [None, None]
    assert reported == [ValueError] and sys.unraisablehook is before
