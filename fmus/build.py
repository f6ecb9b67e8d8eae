"""Every FMU of the project, and the build that ``tora-cosim build`` runs through.

One folder per FMU under ``fmus/``: its ``recipe.py`` (what goes in: slave script and
modules, or C model file and the Python definitions of its interface, or the system a
container FMU is made of), its README.md and its reference sets under
``references/``.  The generic build toolkit (``fmus/toolkit/``) turns a recipe into an
FMU; this module lists the FMUs, builds them in order and adds each one's reference
sets (``extra/org.fmi-standard.fmi-ls-ref/``).
"""

from __future__ import annotations

import importlib
import warnings
from pathlib import Path
from types import ModuleType
from typing import Sequence

from orchestrator.compilers import Platform

from .toolkit.native_build import CompilerNotFound, NativeFmu, build_native
from .toolkit.pythonfmu_build import FmuRecipe, build_fmu
from .toolkit.reference_sets import add_reference_sets

__all__ = [
    "FMI3_FOLDER",
    "FMU_FOLDER",
    "NATIVE_MODELS",
    "PYTHONFMU_MODELS",
    "SYSTEM_MODELS",
    "build_all",
    "build_model",
    "build_native_fmi3",
    "build_system",
    "recipe_module",
]

FMU_FOLDER = Path(__file__).resolve().parent
#: The pythonfmu FMUs (FMI 2.0; Linux x86-64: their shim and pythonfmu's library are Linux libraries).
PYTHONFMU_MODELS = ("ToraPlant", "SsgfptController", "CompromiseController", "ToraSensor")
#: The native FMUs (C; FMI 2.0 and 3.0; a binary for each platform with a compiler).
NATIVE_MODELS = ("ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative")
#: The system FMUs: fmpy's container around a closed loop of the FMUs above
#: (the systems are the application's, orchestrator/tora/system.py).
SYSTEM_MODELS = ("ToraClosedLoop", "ToraClosedLoopNative")
#: Below the build folder: the FMI 3.0 variants of the native FMUs, with the same
#: names, variables and value references.
FMI3_FOLDER = "fmi3"


def recipe_module(model: str) -> ModuleType:
    """``fmus/<model>/recipe.py``: its ``recipe()`` says what goes into the FMU."""
    if model not in (*PYTHONFMU_MODELS, *NATIVE_MODELS, *SYSTEM_MODELS):
        raise KeyError(f"{model}: not an FMU of this project (fmus/build.py lists them)")
    return importlib.import_module(f"{__package__}.{model}.recipe")


def build_model(model: str, out_dir: Path, references: bool = True, cc: str | None = None, version: str = "2.0",
                platforms: Sequence[Platform] | None = None) -> Path:
    """Build one pythonfmu or native FMU into out_dir, with its reference sets unless
    ``references`` is false; returns its path.  ``cc``, ``version`` and ``platforms``
    are the native builder's (fmus.toolkit.native_build.build_native); a pythonfmu FMU
    is FMI 2.0 for its host only."""
    recipe = recipe_module(model).recipe()
    if isinstance(recipe, NativeFmu):
        fmu = build_native(recipe, Path(out_dir), cc, version, platforms)
    elif isinstance(recipe, FmuRecipe):
        if version != "2.0":
            raise ValueError(f"{model}: a pythonfmu FMU is FMI 2.0 only, not {version}")
        fmu = build_fmu(recipe, Path(out_dir))
    else:
        raise ValueError(f"{model}: a system FMU is built from its system (fmus.build.build_system)")
    return add_reference_sets(fmu, FMU_FOLDER / model) if references else fmu


def build_all(out_dir: Path, native: bool = True, platforms: Sequence[Platform] | None = None) -> dict[str, Path]:
    """Build every pythonfmu FMU and (with ``native``) every native FMU for FMI 2.0
    into out_dir; returns model name -> path.

    The native FMUs need a C compiler; without one they are left out with a warning,
    since nothing else depends on them.  They get a binary for each of ``platforms``
    (orchestrator.compilers.Platform; default the host's).
    """
    built = {model: build_model(model, out_dir) for model in PYTHONFMU_MODELS}
    if native:
        for model in NATIVE_MODELS:
            try:
                built[model] = build_model(model, out_dir, platforms=platforms)
            except CompilerNotFound as error:
                warnings.warn(f"{model}.fmu not built: {error}", stacklevel=2)
    return built


def build_native_fmi3(out_dir: Path, cc: str | None = None,
                      platforms: Sequence[Platform] | None = None) -> dict[str, Path]:
    """Build the native FMUs for FMI 3.0 (and ``platforms``, default the host's) into
    out_dir (e.g. out/fmi3/); returns model name -> path.  Raises
    fmus.toolkit.native_build.CompilerNotFound without a C compiler."""
    return {model: build_model(model, out_dir, cc=cc, version="3.0", platforms=platforms) for model in NATIVE_MODELS}


def build_system(system, out_dir: Path, parameter_set: str | None = None, fmi_version: str = "2.0") -> Path:
    """``<system.name>.fmu``: the system (an orchestrator.ssp.SystemSpec) in fmpy's
    container, with the readme and reference sets of ``fmus/<system.name>/`` (an
    FMI 3.0 container for FMI 3.0 components with ``fmi_version="3.0"``)."""
    from .toolkit.system_fmu import build_system_fmu

    folder = recipe_module(system.name).recipe().folder
    fmu = build_system_fmu(system, out_dir, system.name, parameter_set, readme=folder / "README.md",
                            fmi_version=fmi_version)
    return add_reference_sets(fmu, folder)
