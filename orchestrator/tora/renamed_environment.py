"""The environment variables that moved to the generic master's own names.

Until version 0.1.0 the master read ``TORA_COSIM_PURE_PYTHON`` and
``TORA_COSIM_MAX_{FMU,XML}_BYTES``.  The master is generic now and reads
``ORCHESTRATOR_*`` (:mod:`orchestrator.environment`); the old names keep working for
one more release: each entry point of the application maps a set old name onto its new
one (an explicitly set new name wins) and says so in one line on standard error.
"""

from __future__ import annotations

import os
import sys
from typing import MutableMapping, TextIO

from ..environment import MAX_FMU_BYTES_VARIABLE, MAX_XML_BYTES_VARIABLE, PURE_PYTHON_VARIABLE

__all__ = ["RENAMED", "adopt_renamed_variables"]

#: Old name -> new name; the old names are read until version 0.3.0.
RENAMED = {
    "TORA_COSIM_PURE_PYTHON": PURE_PYTHON_VARIABLE,
    "TORA_COSIM_MAX_FMU_BYTES": MAX_FMU_BYTES_VARIABLE,
    "TORA_COSIM_MAX_XML_BYTES": MAX_XML_BYTES_VARIABLE,
}
_said: set[str] = set()


def adopt_renamed_variables(environ: MutableMapping[str, str] | None = None, stream: TextIO | None = None) -> None:
    """Map each set old name onto its new name, with one deprecation line per name and process."""
    environ = os.environ if environ is None else environ
    for old, new in RENAMED.items():
        if old not in environ:
            continue
        if new in environ:
            note = f"it is ignored, {new} is set" if environ[new] != environ[old] else f"{new} is set too"
        else:
            environ[new] = environ[old]
            note = f"read as {new}"
        if old not in _said:
            _said.add(old)
            print(f"tora-cosim: {old} is deprecated (read until version 0.3.0), use {new}: {note}",
                  file=stream or sys.stderr)
