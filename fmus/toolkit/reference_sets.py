"""Ship an FMU's committed cross-check reference sets inside it.

Each FMU of the project has, per scenario and mode, a reference set in its source
folder (written by ``tora-cosim references``, see :mod:`orchestrator.tora.references`)::

    fmus/<Model>/references/<scenario>/<mode>/<Model>_in.csv    the inputs it saw (if it has inputs)
                                              <Model>_ref.csv   its outputs
                                              <Model>_ref.opt   start, stop, step, tolerance
                                              README.md         the command that reproduces it

The FMU carries the same tree under ``extra/org.fmi-standard.fmi-ls-ref/`` with a
manifest, so a tool that has only the FMU can test it alone.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

__all__ = ["REFERENCE_LAYER", "REFERENCES_FOLDER", "add_reference_sets", "reference_files"]

REFERENCE_LAYER = "extra/org.fmi-standard.fmi-ls-ref"
#: Below each FMU's source folder.
REFERENCES_FOLDER = "references"
LS_REF_MANIFEST = """<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
    fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
    fmi-ls:fmi-ls-version="1.0.0-alpha.1"
    fmi-ls:fmi-ls-description="Cross-check reference sets of tora-cosim, one folder per scenario and mode
    (SCENARIO/MODE/): MODEL_in.csv (the inputs this FMU saw in the closed loop, as fmpy simulate
    --input-file applies them), MODEL_ref.csv (its outputs), MODEL_ref.opt, and README.md with the command
    that reproduces them."/>
"""


def reference_files(model_folder: Path) -> list[Path]:
    """The committed reference files of one FMU, sorted (empty if it has none)."""
    root = Path(model_folder) / REFERENCES_FOLDER
    return sorted(path for path in root.rglob("*") if path.is_file()) if root.is_dir() else []


def add_reference_sets(fmu: Path, model_folder: Path) -> Path:
    """Add the reference sets of ``model_folder`` to the FMU (rewritten under a
    temporary name, then renamed); an FMU without committed sets is left as it is."""
    files = reference_files(model_folder)
    if not files:
        return Path(fmu)
    fmu = Path(fmu)
    root = Path(model_folder) / REFERENCES_FOLDER
    partial = fmu.with_suffix(".fmu.part")
    try:
        with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as sink:
            for item in source.infolist():
                if not item.filename.startswith(f"{REFERENCE_LAYER}/"):
                    sink.writestr(item, source.read(item))
            sink.writestr(f"{REFERENCE_LAYER}/fmi-ls-manifest.xml", LS_REF_MANIFEST)
            for path in files:
                sink.write(path, f"{REFERENCE_LAYER}/{path.relative_to(root).as_posix()}")
        partial.replace(fmu)
    except BaseException:  # an interrupted build leaves no part file
        partial.unlink(missing_ok=True)
        raise
    return fmu
