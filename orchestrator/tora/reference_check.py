"""Checking a result against the committed reference sets (``tora-cosim check``): which
model, scenario and mode a result belongs to, and the comparison with their sets
(:mod:`orchestrator.tora.references` writes them)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from fmus.build import FMU_FOLDER

from ..check import check_all, inside, max_errors, read_cross_check_csv, rows_at_result
from ..csvreader import ResultInfo, scan_result
from ..protocol import MasterError
from .constants import INSTANCE_OF_MODEL, MODES
from .references import DEFAULT_MODE, REFERENCE_MODELS, SCENARIO_TOLERANCE, _model, reference_folder
from .scenarios import OVERRIDES

__all__ = ["check_against_references", "default_references", "instance_for"]


def _is_single_fmu(names: tuple[str, ...]) -> bool:
    """A result of one FMU alone names its variables without an instance."""
    return not any("." in name for name in names[1:])


def _scenario_of(result: ResultInfo, fmus_dir: Path) -> str:
    """The committed scenario whose nominal motions the result's qN columns follow
    (all scenarios compared in one pass over the result)."""
    path = result.path
    prefix = "" if _is_single_fmu(result.names) else "controller."
    names = [f"{prefix}qN{i}" for i in (1, 2, 3)]
    if not all(name in result.names for name in names):
        raise MasterError(f"{path}: no qN columns to tell the scenario by; give --scenario "
                          f"({', '.join(OVERRIDES)})")
    jobs, step = [], math.nan
    for scenario in OVERRIDES:
        reference = read_cross_check_csv(
            reference_folder(fmus_dir, "SsgfptController", scenario, DEFAULT_MODE) / "SsgfptController_ref.csv"
        )
        step = float(np.median(np.diff(reference["time"])))
        # Compared where both have rows: within the result's time range (beyond a shorter
        # result np.interp would hold its last value) and at its own rows if it has fewer.
        reference = reference[inside(reference["time"], result.first_time, result.last_time)]
        shared = rows_at_result(reference, result) if len(reference) else None
        if shared is not None:
            reference = reference[shared]
        jobs.append((reference, [(name, f"qN{i}") for i, name in enumerate(names, start=1)]))
    compared = [job for job in jobs if len(job[0])]
    errors = max_errors(result, compared) if compared else []
    matches = iter(errors)
    for scenario, (reference, _) in zip(OVERRIDES, jobs):
        if len(reference) and all(error <= SCENARIO_TOLERANCE for error in next(matches)):
            return scenario
    spacing = result.spacing
    if abs(spacing - step) > 1e-9 * step:
        # Row k+1 holds qN(t_k): a run on another communication step cannot match.
        raise MasterError(f"{path}: its nominal motions match none of the scenarios {', '.join(OVERRIDES)} at the "
                          f"references' times (its rows are {spacing:g} s apart; a run on another communication "
                          f"step than their {step:g} s cannot match): give --scenario to compare anyway, or "
                          f"--reference")
    raise MasterError(f"{path}: its nominal motions are none of the scenarios {', '.join(OVERRIDES)}; "
                      "name the reference with --reference")


def _mode_of(result: ResultInfo) -> str:
    """Any cycle with adaptivity on means the adaptive run."""
    column = next((c for c in ("controller.adaptivity_on", "adaptivity_on") if c in result.names), None)
    if column is None:
        raise MasterError(f"{result.path}: no adaptivity_on column to tell the mode by; give --mode "
                          f"({', '.join(MODES)})")
    index = result.column(column)
    return "adaptive" if result.minimum[index] != 0 or result.maximum[index] != 0 else "non_adaptive"


def _model_of(result: ResultInfo) -> str:
    """A single FMU's result: the model with the most reference columns, all of which
    the result has (the first of equals: a native twin's sets are the same)."""
    names = set(result.names)
    candidates = [m for m in REFERENCE_MODELS if m.instance is not None and set(m.columns) <= names]
    if not candidates:
        raise MasterError(f"{result.path}: its columns fit no model's reference set; give --model or --reference")
    return max(candidates, key=lambda m: len(m.columns)).name


def default_references(
    result_path: Path,
    model: str | None = None,
    scenario: str | None = None,
    mode: str | None = None,
    fmus_dir: Path = FMU_FOLDER,
    info: ResultInfo | None = None,
) -> list[tuple[Path, str | None]]:
    """The committed reference files (and the instance their columns belong to) for a result.

    A result of the default system (columns ``instance.variable``) is checked against
    its blocks' sets, unless ``model`` names one (e.g. ``ToraClosedLoop`` for a Jacobi
    run or the closed-loop FMU); a result of one FMU (bare names) against that FMU's
    set.  Scenario and mode are read from the result (qN and adaptivity_on) unless given.
    ``info``: the result's :func:`~orchestrator.csvreader.scan_result`, if made already.
    """
    result = info or scan_result(result_path)
    single = _is_single_fmu(result.names)
    if scenario is not None and scenario not in OVERRIDES:
        raise MasterError(f"--scenario {scenario!r}: not one of {', '.join(OVERRIDES)}")
    if mode is not None and mode not in MODES:
        raise MasterError(f"--mode {mode!r}: not one of {', '.join(MODES)}")
    scenario = scenario or _scenario_of(result, fmus_dir)
    mode = mode or _mode_of(result)
    if model is not None:
        models = [_model(model)]
    elif single:
        models = [_model(_model_of(result))]
    else:
        models = [_model(name) for name in INSTANCE_OF_MODEL]
    references = []
    for entry in models:
        path = reference_folder(fmus_dir, entry.name, scenario, mode) / f"{entry.name}_ref.csv"
        if not path.exists():
            raise MasterError(f"{path}: missing reference (regenerate with 'tora-cosim references')")
        references.append((path, None if single else entry.instance))
    return references


def instance_for(reference: Path, explicit: str | None) -> str | None:
    """The instance a reference file belongs to: given, or from its <Model>_ref name."""
    if explicit is not None:
        return explicit
    model = Path(reference).name.removesuffix("_ref.csv")
    return next((m.instance for m in REFERENCE_MODELS if m.name == model), None)


def check_against_references(
    result: Path,
    references: list[Path],
    instance: str | None,
    atol: float,
    rtol: float,
    selection: Mapping[str, str | None] | None = None,
    overlap: bool = False,
) -> tuple[str, bool]:
    """``tora-cosim check``: the report to print and whether every reference passed.

    Without ``references``: the committed sets for the result (``selection`` may
    name ``model``, ``scenario`` and ``mode``, see :func:`default_references`).  With
    ``overlap`` a shorter run is compared on the references' overlapping part."""
    info = scan_result(result)  # one validating pass; the comparison is one more
    if references:
        single = _is_single_fmu(info.names)
        pairs = [(path, None if single else instance_for(path, instance)) for path in references]
    else:
        pairs = default_references(result, **{k: v for k, v in (selection or {}).items() if v is not None}, info=info)
    reports = check_all(result, pairs, atol, rtol, overlap, info=info)
    passed = all(report.passed for report in reports)
    lines = [report.describe() for report in reports]
    lines.append("check passed" if passed else "check FAILED")
    return "\n".join(lines), passed


