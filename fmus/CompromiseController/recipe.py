"""CompromiseController.fmu: the optimal-compromise controller as a pythonfmu FMU, with the
`controller` package inside as `compromisecontroller_law`.

Built by fmus.toolkit.pythonfmu_build from ``compromisecontroller_slave.py`` (the slave class)
and what it lists here; ``tora-cosim build`` builds it into ``out/`` (fmus/build.py).
"""

from __future__ import annotations

import functools
from pathlib import Path

import controller
from fmus.toolkit.pythonfmu_build import FmuRecipe

__all__ = ["recipe"]

FOLDER = Path(__file__).resolve().parent
#: The control laws (stdlib only), copied into the FMU under a private name.
CONTROLLER_PACKAGE = Path(controller.__file__).resolve().parent


@functools.lru_cache(maxsize=1)
def recipe() -> FmuRecipe:
    """What goes into CompromiseController.fmu."""
    return FmuRecipe(FOLDER.name, "compromisecontroller", FOLDER, packages={"compromisecontroller_law": CONTROLLER_PACKAGE})
