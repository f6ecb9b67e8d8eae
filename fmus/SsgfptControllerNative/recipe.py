"""SsgfptControllerNative.fmu: the SSGFPT controller in C (ssgfptcontroller_native.c),
with no Python inside, FMI 2.0 and 3.0.

Its interface is that of the pythonfmu-built SsgfptController.fmu, taken from the
same declarations, never written twice by hand: the parameters from
``controller/parameters.py`` (``ControllerParameters`` and its field metadata), the
signals, ``x_star``, the description and the DefaultExperiment from
``controller/interface.py``, the table the pythonfmu slave script registers too.  The
C file's MODEL_VARIABLES table is checked against these definitions before compiling
(``python -m fmus.SsgfptControllerNative.recipe`` prints the table as it must read).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from fmus.toolkit.native_build import NativeFmu, describe, parameter_variables, render_variable_table

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "model_variables", "recipe"]

FOLDER = Path(__file__).resolve().parent
MODEL_IDENTIFIER = FOLDER.name
SOURCE = FOLDER / "ssgfptcontroller_native.c"


def model_variables() -> list[dict]:
    """The controller's variables in value-reference order, as SsgfptController.fmu
    declares them (pythonfmu numbers them in registration order): the parameters,
    x_star, the inputs, the outputs.  ``value`` is what the Python slave starts a
    variable without a start attribute with."""
    from controller import interface
    from controller.parameters import ControllerParameters

    variables = parameter_variables(ControllerParameters)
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


@functools.lru_cache(maxsize=1)
def recipe() -> NativeFmu:
    """The controller's NativeFmu (controller/interface.py is read on first use, not at import)."""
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


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
