"""orchestrator.collection: garbage collection deferred while a command starts, and
back on (what exists frozen) when its work begins; nothing if someone else turned it off."""

from __future__ import annotations

import gc

import pytest

from orchestrator import collection


@pytest.fixture(autouse=True)
def restore_collection():
    enabled = gc.isenabled()
    yield
    collection.resume(freeze=False)
    (gc.enable if enabled else gc.disable)()


def test_defer_then_resume_freezes_what_exists_and_collects_again():
    gc.enable()
    collection.defer()
    assert not gc.isenabled()
    kept = [object() for _ in range(10)]  # noqa: F841 - objects made while deferred
    before = gc.get_freeze_count()
    collection.resume()
    assert gc.isenabled() and gc.get_freeze_count() > before
    gc.unfreeze()


def test_resume_at_the_end_does_not_freeze():
    gc.enable()
    collection.defer()
    before = gc.get_freeze_count()
    collection.resume(freeze=False)
    assert gc.isenabled() and gc.get_freeze_count() == before


def test_a_collector_someone_else_switched_off_stays_off():
    gc.disable()
    collection.defer()
    collection.resume()
    assert not gc.isenabled()


def test_resume_without_defer_changes_nothing():
    gc.enable()
    before = gc.get_freeze_count()
    collection.resume()
    assert gc.isenabled() and gc.get_freeze_count() == before
