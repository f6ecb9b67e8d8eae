"""ToraPlantNative.fmu: the exact TORA in C (toraplant_native.c), FMI 2.0 and 3.0,
co-simulation and Model Exchange.

Its interface is ToraPlant.fmu's, read from the same declarations in
``fmus/ToraPlant/toraplant_physics.py`` (``PlantParameters`` and its field metadata,
``INPUT_SIGNALS``, ``OUTPUT_SIGNALS``); the C file's MODEL_VARIABLES table is checked
against them before compiling (``python -m fmus.ToraPlantNative.recipe`` prints the
table as it must read).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from types import ModuleType

from fmus.toolkit.native_build import (
    NativeFmu,
    input_variables,
    load_model_module,
    output_variables,
    parameter_variables,
    render_variable_table,
)

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "load_physics", "model_variables", "recipe"]

FOLDER = Path(__file__).resolve().parent
MODEL_IDENTIFIER = FOLDER.name
SOURCE = FOLDER / "toraplant_native.c"
PHYSICS = FOLDER.parent / "ToraPlant" / "toraplant_physics.py"
#: As ToraPlant.fmu's DefaultExperiment (toraplant_slave.ToraPlant.default_experiment).
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 30.0, "stepSize": 0.001}
#: The plant's Model Exchange form: q' = dq, dq' = ddq (the STATES of toraplant_native.c).
DERIVATIVES = {f"dq{i}": f"q{i}" for i in (1, 2, 3)} | {f"ddq{i}": f"dq{i}" for i in (1, 2, 3)}


def load_physics() -> ModuleType:
    """toraplant_physics.py, the plant's physics (parameters, signals, start values)."""
    return load_model_module(PHYSICS, "_tora_native_build_physics")


def model_variables(physics: ModuleType | None = None) -> list[dict]:
    """The plant's variables in value-reference order, as ToraPlant.fmu declares them.

    Each is a dict with name, causality, variability (None: the default, continuous),
    description and start (None: no start attribute).
    """
    physics = physics or load_physics()
    return [*parameter_variables(physics.PlantParameters, {"float": "Real"}), *input_variables(physics.INPUT_SIGNALS),
            *output_variables(physics.OUTPUT_SIGNALS)]


@functools.lru_cache(maxsize=1)
def recipe() -> NativeFmu:
    """The plant's NativeFmu (its physics is read when the variables are asked for)."""
    return NativeFmu(
        MODEL_IDENTIFIER,
        "Exact TORA variant of Tar, Bito, Rudas (2016), eq. (4); Dormand-Prince RK 4(5) inside; native C",
        SOURCE,
        "toraplant_physics",
        model_variables,
        DEFAULT_EXPERIMENT,
        derivatives=DERIVATIVES,
    )


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
