"""The environment variables the generic master reads, named once.

Every name starts with ``ORCHESTRATOR_``: the master's own, not an application's.  An
application that renamed its variables may map old names onto these before a run.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = [
    "COMPILER_VARIABLE_PREFIX", "MAX_FMU_BYTES_VARIABLE", "MAX_XML_BYTES_VARIABLE", "PURE_PYTHON_VARIABLE", "pure_python_requested",
    "user_cache_root",
]

#: Set to anything but "" or "0": step in Python, never with the C kernel.
PURE_PYTHON_VARIABLE = "ORCHESTRATOR_PURE_PYTHON"
#: + a platform tuple (upper case, "_" for "-"): the C compiler for that platform.
COMPILER_VARIABLE_PREFIX = "ORCHESTRATOR_CC_"
#: Bytes an unpacked FMU may hold (orchestrator.archives).
MAX_FMU_BYTES_VARIABLE = "ORCHESTRATOR_MAX_FMU_BYTES"
#: Bytes an SSD, parameter values file or model description may hold (orchestrator.archives).
MAX_XML_BYTES_VARIABLE = "ORCHESTRATOR_MAX_XML_BYTES"


def pure_python_requested() -> bool:
    """Whether the environment asks for the Python stepping loop."""
    return os.environ.get(PURE_PYTHON_VARIABLE, "") not in ("", "0")


def user_cache_root() -> Path:
    """``$XDG_CACHE_HOME`` if it is an absolute path (the XDG rule), else ``~/.cache``."""
    base = os.environ.get("XDG_CACHE_HOME")
    return Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
