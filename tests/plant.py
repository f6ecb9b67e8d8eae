"""The plant's physics module for the tests, imported from its FMU folder by path.

``fmus/ToraPlant/toraplant_physics.py`` ships inside the FMU under that module name
and is not part of a package; the tests load it once under a name of their own.
"""

from __future__ import annotations

from tests.paths import ROOT, load_module_by_path

physics = load_module_by_path(ROOT / "fmus" / "ToraPlant" / "toraplant_physics.py", "tests_toraplant_physics")
DormandPrince45 = physics.DormandPrince45
IntegrationError = physics.IntegrationError
PlantParameters = physics.PlantParameters
ToraDynamics = physics.ToraDynamics

__all__ = ["DormandPrince45", "IntegrationError", "PlantParameters", "ToraDynamics", "physics"]
