"""orchestrator.startup_gc: garbage collection deferred while a command starts, and
back on (what exists frozen) when its work begins; nothing if someone else turned it off."""

from __future__ import annotations

import gc

import pytest

from orchestrator import startup_gc


@pytest.fixture(autouse=True)
def restore_collection():
    enabled = gc.isenabled()
    yield
    startup_gc.resume(freeze=False)
    (gc.enable if enabled else gc.disable)()


def test_defer_then_resume_freezes_what_exists_and_collects_again():
    gc.enable()
    startup_gc.defer()
    assert not gc.isenabled()
    kept = [object() for _ in range(10)]  # noqa: F841 - objects made while deferred
    before = gc.get_freeze_count()
    startup_gc.resume()
    assert gc.isenabled() and gc.get_freeze_count() > before
    gc.unfreeze()


def test_resume_at_the_end_does_not_freeze():
    gc.enable()
    startup_gc.defer()
    before = gc.get_freeze_count()
    startup_gc.resume(freeze=False)
    assert gc.isenabled() and gc.get_freeze_count() == before


def test_a_collector_someone_else_switched_off_stays_off():
    gc.disable()
    startup_gc.defer()
    startup_gc.resume()
    assert not gc.isenabled()


def test_resume_without_defer_changes_nothing():
    gc.enable()
    before = gc.get_freeze_count()
    startup_gc.resume()
    assert gc.isenabled() and gc.get_freeze_count() == before
