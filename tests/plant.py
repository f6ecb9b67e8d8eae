"""The plant's physics module for the tests, imported from its FMU folder by path.

``fmus/ToraPlant/toraplant_physics.py`` ships inside the FMU under that module name
and is not part of a package; the tests load it once under a name of their own.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_PATH = Path(__file__).resolve().parents[1] / "fmus" / "ToraPlant" / "toraplant_physics.py"
_NAME = "tests_toraplant_physics"


def _load():
    if _NAME in sys.modules:
        return sys.modules[_NAME]
    spec = importlib.util.spec_from_file_location(_NAME, _PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[_NAME] = module  # dataclasses looks the module up while it builds the classes
    spec.loader.exec_module(module)
    return module


physics = _load()
DormandPrince45 = physics.DormandPrince45
IntegrationError = physics.IntegrationError
PlantParameters = physics.PlantParameters
ToraDynamics = physics.ToraDynamics

__all__ = ["DormandPrince45", "IntegrationError", "PlantParameters", "ToraDynamics", "physics"]
