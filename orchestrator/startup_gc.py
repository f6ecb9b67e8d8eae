"""Garbage collection while a command starts: off during its imports, frozen when its
work begins.

Starting a command imports numpy, fmpy and, for a sweep, Dask: a few hundred thousand
objects that live as long as the process.  CPython's cyclic collector runs after every
700 new container objects, and its older-generation passes walk all of them again and
again; on a short parameter sweep that was 0.11 s of its 0.88 s.  So the command
line switches
collection off at its start (:func:`defer`) and on again when the work begins
(:func:`resume`), first moving everything made so far into the permanent generation
(``gc.freeze``): it is never scanned again, neither here nor in worker processes forked
from here, as the Python documentation of ``gc.freeze`` recommends before ``fork()``.
"""

from __future__ import annotations

import gc

__all__ = ["defer", "resume"]

_deferred = False


def defer() -> None:
    """Collection off until :func:`resume`; nothing if it is off already."""
    global _deferred
    if gc.isenabled():
        gc.disable()
        _deferred = True


def resume(freeze: bool = True) -> None:
    """Collection on again, what exists now frozen first (``freeze=False`` at the end of
    a command, where freezing would only keep garbage); nothing unless :func:`defer`
    switched it off."""
    global _deferred
    if _deferred:
        _deferred = False
        if freeze:
            gc.freeze()
        gc.enable()
