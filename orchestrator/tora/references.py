"""Regenerate the committed reference results of the default scenario.

Nothing calls this implicitly: ``tora-cosim references`` (in a source checkout)
is the one way they change.  Per FMU, in the FMI cross-check layout:

    fmus/<Model>/<Model>_ref.csv, <Model>_ref.opt                  adaptive (the FMU defaults)
    fmus/<Model>/non_adaptive/<Model>_ref.csv, <Model>_ref.opt     controller.adaptive = false

with a reduced set of columns (constants.REFERENCE_COLUMNS) at every millisecond.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.build import FMU_FOLDER

from ..check import check_all, read_cross_check_csv
from ..protocol import MasterError
from .api import simulate
from .constants import (
    DEFAULT_BUILD_DIR,
    DEFAULT_STEP_SIZE,
    DEFAULT_STOP_TIME,
    INSTANCE_OF_MODEL,
    MODE_PARAMETER,
    MODES,
    REFERENCE_COLUMNS,
)

__all__ = [
    "check_against_references",
    "default_references",
    "instance_for",
    "reference_folder",
    "regenerate_references",
    "write_references",
]

PLANT_RTOL = 1e-10


def reference_folder(fmus_dir: Path, model: str, mode: str) -> Path:
    folder = Path(fmus_dir) / model
    return folder if mode == "adaptive" else folder / mode


def write_references(system: Path, fmus_dir: Path) -> list[Path]:
    """Run both modes of the default scenario and write the reference files."""
    written = []
    for mode, adaptive in MODES.items():
        frame = simulate(
            system,
            stop_time=DEFAULT_STOP_TIME,
            step_size=DEFAULT_STEP_SIZE,
            parameters={MODE_PARAMETER: adaptive},
        )
        for model, instance in INSTANCE_OF_MODEL.items():
            folder = reference_folder(fmus_dir, model, mode)
            folder.mkdir(parents=True, exist_ok=True)
            columns = REFERENCE_COLUMNS[model]
            csv = folder / f"{model}_ref.csv"
            with open(csv, "w") as out:
                out.write(",".join(f'"{name}"' for name in ["time", *columns]) + "\n")
                data = frame[["time", *(f"{instance}.{c}" for c in columns)]].to_numpy()
                for row in data.tolist():
                    out.write(",".join(repr(v) for v in row) + "\n")
            opt = folder / f"{model}_ref.opt"
            opt.write_text(
                f"StartTime, 0.0\nStopTime, {DEFAULT_STOP_TIME!r}\nStepSize, {DEFAULT_STEP_SIZE!r}\n"
                f"RelTol, {PLANT_RTOL!r}\n"
            )
            written += [csv, opt]
    return written


def default_references(result_path: Path) -> list[tuple[Path, str]]:
    """The committed references of the default scenario for the result's mode.

    The mode is read from the result: any cycle with adaptivity on means the
    adaptive run.
    """
    result = read_cross_check_csv(result_path)
    column = "controller.adaptivity_on"
    if column not in result.dtype.names:
        raise MasterError(f"{result_path}: no column {column!r}; name the reference with --reference")
    mode = "adaptive" if np.any(result[column] != 0) else "non_adaptive"
    references = []
    for model, instance in INSTANCE_OF_MODEL.items():
        path = reference_folder(FMU_FOLDER, model, mode) / f"{model}_ref.csv"
        if not path.exists():
            raise MasterError(f"{path}: missing reference (regenerate with 'tora-cosim references')")
        references.append((path, instance))
    return references


def instance_for(reference: Path, explicit: str | None) -> str | None:
    """The instance a reference file belongs to: given, or from its <Model>_ref name."""
    if explicit is not None:
        return explicit
    model = Path(reference).name.removesuffix("_ref.csv")
    return INSTANCE_OF_MODEL.get(model)


def check_against_references(
    result: Path, references: list[Path], instance: str | None, atol: float, rtol: float
) -> tuple[str, bool]:
    """``tora-cosim check``: the report to print and whether every reference passed.
    Without ``references``: the committed ones of the result's mode."""
    if references:
        pairs = [(path, instance_for(path, instance)) for path in references]
    else:
        pairs = default_references(result)
    reports = check_all(result, pairs, atol, rtol)
    passed = all(report.passed for report in reports)
    lines = [report.describe() for report in reports]
    lines.append("check passed" if passed else "check FAILED")
    return "\n".join(lines), passed


def regenerate_references(system: Path | None = None, fmus_dir: Path | None = None) -> list[Path]:
    """``tora-cosim references``: run the default scenario (a fresh build unless a
    system is given) and rewrite the reference files under ``fmus_dir``."""
    from .system import build_default_system

    return write_references(system or build_default_system(DEFAULT_BUILD_DIR), fmus_dir or FMU_FOLDER)
