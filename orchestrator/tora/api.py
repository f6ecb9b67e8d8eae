"""The Python API of tora-cosim: the generic session functions with the project's
defaults (the ToraClosedLoop system, built on first use; 30 s at 1 ms)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .. import session
from ..session import Prepared, parse_assignment, resolve_connections, split_instance_variable
from .constants import DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME
from .renamed_environment import adopt_renamed_variables
from .system import default_system, resolve_system

__all__ = [
    "Prepared",
    "default_system",
    "open_execution",
    "parse_assignment",
    "prepared_system",
    "resolve_connections",
    "run_components",
    "simulate",
    "split_instance_variable",
]

_DEFAULTS = {"default_stop_time": DEFAULT_STOP_TIME, "default_step_size": DEFAULT_STEP_SIZE}


def simulate(system: str | Path | None = None, **options):
    """Co-simulate an SSP system and return its results as a pandas DataFrame.

    ``system`` is an .ssp path (default: :func:`default_system`, built on first use in the
    per-user cache ``~/.cache/tora-cosim/<version>/build/``, never in the working folder);
    the options are those of :func:`orchestrator.session.simulate` (``stop_time``,
    ``step_size``, ``parameters``, ``algorithm``, ``parameter_set``, ``replace``,
    ``connect``, ``unconnected``, ``output``, ``record``, ``output_interval``,
    ``progress``, ``observers``); stop time and step default to the SSP's, then to
    30 s and 1 ms.
    """
    adopt_renamed_variables()
    return session.simulate(resolve_system(system), **{**_DEFAULTS, **options})


@contextmanager
def prepared_system(system: str | Path | None = None, *args, **options) -> Iterator[Prepared]:
    """:func:`orchestrator.session.prepared_system` with the project's defaults."""
    adopt_renamed_variables()
    path = resolve_system(system)
    with session.prepared_system(path, *args, **{**_DEFAULTS, **options}) as prepared:
        yield prepared


@contextmanager
def open_execution(*args, **options) -> Iterator:
    """:func:`orchestrator.session.open_execution`, reading the renamed environment variables."""
    adopt_renamed_variables()
    with session.open_execution(*args, **options) as execution:
        yield execution


def run_components(*args, **options):
    """:func:`orchestrator.session.run_components`, reading the renamed environment variables."""
    adopt_renamed_variables()
    return session.run_components(*args, **options)
