"""The FMI cross-check repository layout of our FMUs (``tora-cosim build --cross-check DIR``).

One folder per FMU, as the FMI cross-check rules and ``fmpy.cross_check`` expect::

    DIR/fmus/2.0/cs/linux64/tora-cosim/<version>/<Model>/<Model>.fmu
                                                         <Model>_in.csv   (if it has inputs)
                                                         <Model>_ref.csv
                                                         <Model>_ref.opt
                                                         README.md

The reference set is the default one (scenario ``independent``, mode ``adaptive``:
the FMU defaults, so a cross-check tool that sets no start values reproduces it),
taken from the FMU itself (``extra/org.fmi-standard.fmi-ls-ref/``).
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

from fmus.toolkit.reference_sets import REFERENCE_LAYER

from .. import __version__
from ..protocol import MasterError
from .references import DEFAULT_MODE, DEFAULT_SCENARIO, REFERENCE_MODELS, set_readme, start_values

__all__ = ["TOOL_ID", "cross_check_folder", "write_cross_check_repository"]

TOOL_ID = "tora-cosim"
FMI_VERSION, FMI_TYPE, PLATFORM = "2.0", "cs", "linux64"
SUFFIXES = ("_in.csv", "_ref.csv", "_ref.opt")


def cross_check_folder(repository: Path, model: str) -> Path:
    return Path(repository) / "fmus" / FMI_VERSION / FMI_TYPE / PLATFORM / TOOL_ID / __version__ / model


def write_cross_check_repository(build_dir: Path, repository: Path) -> list[Path]:
    """Copy every built FMU of REFERENCE_MODELS with its default reference set and a
    readme into the cross-check layout; returns the model folders."""
    folders = []
    for model in REFERENCE_MODELS:
        fmu = Path(build_dir) / f"{model.name}.fmu"
        if not fmu.exists() or model.parameters:
            continue  # e.g. a native FMU on a machine without a C compiler; a set that needs start values
        values = start_values(model, DEFAULT_SCENARIO, DEFAULT_MODE, fmu)
        if values:
            raise MasterError(f"{model.name}: the default reference set needs start values; "
                              "cross-check tools set none")
        folder = cross_check_folder(repository, model.name)
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        shutil.copy2(fmu, folder / fmu.name)
        prefix = f"{REFERENCE_LAYER}/{DEFAULT_SCENARIO}/{DEFAULT_MODE}/{model.name}"
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            if f"{prefix}_ref.csv" not in names:
                raise MasterError(f"{fmu}: carries no reference set {DEFAULT_SCENARIO}/{DEFAULT_MODE} "
                                  "(regenerate with 'tora-cosim references', then build)")
            for suffix in SUFFIXES:
                if f"{prefix}{suffix}" in names:
                    (folder / f"{model.name}{suffix}").write_bytes(archive.read(f"{prefix}{suffix}"))
        (folder / "README.md").write_text(
            f"tora-cosim {__version__}: {model.name}.fmu, FMI {FMI_VERSION} co-simulation, {PLATFORM}.\n\n"
            + set_readme(model.name, DEFAULT_SCENARIO, DEFAULT_MODE, values, fmu=f"{model.name}.fmu", folder="")
        )
        folders.append(folder)
    return folders
