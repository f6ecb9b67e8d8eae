"""ToraClosedLoop.fmu: the closed loop of ToraPlant.fmu and SsgfptController.fmu
as one FMU, in fmpy's container (fmus.toolkit.system_fmu).

What it is made of is the system ``ToraClosedLoop.ssp`` that ``tora-cosim build`` writes
(orchestrator/tora/system.py: the FMUs, the connections, the Jacobi parameter set);
this folder holds its README.md and reference sets.
"""

from __future__ import annotations

from pathlib import Path

from fmus.toolkit.system_fmu import SystemFmuRecipe

__all__ = ["recipe"]

FOLDER = Path(__file__).resolve().parent


def recipe() -> SystemFmuRecipe:
    """The folder of ToraClosedLoop.fmu."""
    return SystemFmuRecipe(FOLDER.name, FOLDER)
