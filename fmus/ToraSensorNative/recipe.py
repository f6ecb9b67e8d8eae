"""ToraSensorNative.fmu: the TORA sensor in C (torasensor_native.c), with no Python
inside, FMI 2.0 and 3.0, co-simulation only.

Its interface is that of the pythonfmu-built ToraSensor.fmu, taken from the same
declarations in ``fmus/ToraSensor/torasensor_model.py`` (``SensorParameters`` and its
field metadata, ``INPUT_SIGNALS``, ``OUTPUT_SIGNALS``, ``OUTPUT_DEPENDENCIES``), never
written twice by hand; the C file's MODEL_VARIABLES table is checked against them
before compiling (``python -m fmus.ToraSensorNative.recipe`` prints the table as it
must read).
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

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "load_model", "model_variables", "recipe"]

FOLDER = Path(__file__).resolve().parent
MODEL_IDENTIFIER = FOLDER.name
SOURCE = FOLDER / "torasensor_native.c"
MODEL = FOLDER.parent / "ToraSensor" / "torasensor_model.py"
#: As ToraSensor.fmu's DefaultExperiment (torasensor_slave.ToraSensor.default_experiment).
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 30.0, "stepSize": 0.001}


def load_model() -> ModuleType:
    """torasensor_model.py, the sensor's plain model (parameters, channels)."""
    return load_model_module(MODEL, "_tora_native_build_sensor")


def model_variables(model: ModuleType | None = None) -> list[dict]:
    """The sensor's variables in value-reference order, as ToraSensor.fmu declares them."""
    model = model or load_model()
    return [*parameter_variables(model.SensorParameters, {"float": "Real", "int": "Integer"}),
            *input_variables(model.INPUT_SIGNALS), *output_variables(model.OUTPUT_SIGNALS, "discrete", value=0.0)]


@functools.lru_cache(maxsize=1)
def recipe() -> NativeFmu:
    """The sensor's NativeFmu (its definitions are read on first use, not at import)."""
    model = load_model()
    return NativeFmu(
        MODEL_IDENTIFIER,
        "Sensor for the TORA signals: delay, bias, Gaussian noise (seeded), quantization, low-pass; native C",
        SOURCE,
        "fmus/ToraSensor/torasensor_model.py",
        lambda: model_variables(model),
        DEFAULT_EXPERIMENT,
        dependencies=dict(model.OUTPUT_DEPENDENCIES),
    )


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
