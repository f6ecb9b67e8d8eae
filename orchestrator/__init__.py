"""A small fixed-step co-simulation master on fmpy, and its tools: SSP system files,
observers, result checks, archive and temporary-folder hygiene.

The modules of this package are the generic core.  One application is built on it,
in the sub-package ``orchestrator.tora`` (its command line, defaults and studies);
``orchestrator.api`` is that application's Python API, kept at this path for its users.
The core never imports the application (tests/unit/test_layers.py checks it).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
