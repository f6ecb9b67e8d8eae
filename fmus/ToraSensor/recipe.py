"""ToraSensor.fmu: the sensor (torasensor_model.py) as a pythonfmu FMU.

Built by fmus.toolkit.pythonfmu_build from ``torasensor_slave.py`` (the slave class)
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
    """What goes into ToraSensor.fmu."""
    return FmuRecipe(FOLDER.name, "torasensor", FOLDER, modules=("torasensor_model.py",))
