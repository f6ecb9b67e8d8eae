"""ToraPlant.fmu: the exact TORA (toraplant_physics.py) as a pythonfmu FMU.

Built by fmus.toolkit.pythonfmu_build from ``toraplant_slave.py`` (the slave class)
and what it lists here; ``tora-cosim build`` builds it into ``out/`` (fmus/build.py).
"""

from __future__ import annotations

import functools
from pathlib import Path

from fmus.toolkit.pythonfmu_build import FmuRecipe

__all__ = ["recipe"]

FOLDER = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=1)
def recipe() -> FmuRecipe:
    """What goes into ToraPlant.fmu."""
    return FmuRecipe(FOLDER.name, "toraplant", FOLDER, modules=("toraplant_physics.py",))
