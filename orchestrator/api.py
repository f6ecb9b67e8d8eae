"""The Python API, where users import it from: ``from orchestrator.api import simulate``.

A facade over the application layer (:mod:`orchestrator.tora.api`), which adds the
project's default system to the generic :mod:`orchestrator.session`.  The generic core
(protocol, master, fmu_slave, stepper, ssp, observers, check, session) never imports
this module or the application.
"""

from .tora.api import (
    Prepared,
    default_system,
    open_execution,
    parse_assignment,
    prepared_system,
    resolve_connections,
    run_components,
    simulate,
    split_instance_variable,
)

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
