"""Build SsgfptControllerNative.fmu: the SSGFPT controller in C, with no Python inside.

Its interface is that of the pythonfmu-built SsgfptController.fmu, taken from the
same declarations, never written twice by hand: the parameters from
``controller/parameters.py`` (``ControllerParameters`` and its field metadata), the
signals, ``x_star``, the description and the DefaultExperiment from
``controller/interface.py``, the table the pythonfmu slave script registers too.  The
C file's MODEL_VARIABLES table is checked against these definitions before compiling
(``python -m fmus.native_controller`` prints the table as it must read).
"""

from __future__ import annotations

import functools
import sys
from dataclasses import fields
from pathlib import Path
from typing import Sequence

from orchestrator.compilers import Platform

from .native_build import FMU_FOLDER, NativeBuildError, NativeFmu, build_native, describe, render_variable_table

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "build_native_controller", "controller_fmu", "model_variables"]

MODEL_IDENTIFIER = "SsgfptControllerNative"
SOURCE = FMU_FOLDER / MODEL_IDENTIFIER / "ssgfptcontroller_native.c"
_TYPES = {"float": "Real", "int": "Integer", "bool": "Boolean"}


def model_variables() -> list[dict]:
    """The controller's variables in value-reference order, as SsgfptController.fmu
    declares them (pythonfmu numbers them in registration order): the parameters,
    x_star, the inputs, the outputs.  ``value`` is what the Python slave starts a
    variable without a start attribute with."""
    from controller import interface
    from controller.parameters import ControllerParameters

    defaults = ControllerParameters()
    variables = []
    for f in fields(ControllerParameters):
        kind = _TYPES.get(f.type if isinstance(f.type, str) else f.type.__name__)
        if kind is None:
            raise NativeBuildError(f"ControllerParameters.{f.name}: type {f.type} has no FMI type")
        variables.append(
            {
                "name": f.name,
                "type": kind,
                "causality": "parameter",
                "variability": f.metadata["variability"],
                "description": describe(f.metadata["description"], f.metadata["unit"]),
                "unit": f.metadata["unit"],
                "start": getattr(defaults, f.name),
            }
        )
    for name, kind, text, unit in interface.CALCULATED:
        variables.append({"name": name, "type": kind, "causality": "calculatedParameter", "variability": "fixed",
                          "description": describe(text, unit), "unit": unit, "start": None})
    for causality, signals, variability in (("input", interface.INPUTS, None),
                                            ("output", interface.OUTPUTS, "discrete")):
        for name, kind, text, unit, start in signals:
            variables.append(
                {
                    "name": name,
                    "type": kind,
                    "causality": causality,
                    "variability": variability,
                    "description": describe(text, unit),
                    "unit": unit,
                    "start": start if causality == "input" else None,
                    "value": start,
                }
            )
    return variables


def _controller() -> NativeFmu:
    from controller import interface

    experiment = interface.DEFAULT_EXPERIMENT
    return NativeFmu(
        MODEL_IDENTIFIER,
        f"{interface.DESCRIPTION}; native C",
        SOURCE,
        "controller/parameters.py and controller/interface.py",
        model_variables,
        {"startTime": float(experiment["start_time"]), "stopTime": float(experiment["stop_time"]),
         "stepSize": float(experiment["step_size"])},
    )


@functools.lru_cache(maxsize=1)
def controller_fmu() -> NativeFmu:
    """The NativeFmu of the controller (its definitions are read on first use, not at import)."""
    return _controller()


def build_native_controller(out_dir: Path, cc: str | None = None, version: str = "2.0",
                            platforms: Sequence[Platform] | None = None) -> Path:
    """Build SsgfptControllerNative.fmu (FMI ``version``, for ``platforms``) into out_dir
    and return its path (see fmus.native_build.build_native: CompilerNotFound without a
    C compiler)."""
    return build_native(controller_fmu(), out_dir, cc, version, platforms)


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
