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
from typing import Sequence

from fmus.toolkit.native_build import (
    NativeFmu,
    build_native,
    describe,
    load_model_module,
    parameter_variables,
    render_variable_table,
)
from orchestrator.compilers import Platform

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "build", "load_model", "model_variables", "recipe"]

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
    variables = parameter_variables(model.SensorParameters, {"float": "Real", "int": "Integer"})
    for name, text, unit, start in model.INPUT_SIGNALS:
        variables.append(dict(name=name, causality="input", variability=None, description=describe(text, unit),
                              unit=unit, start=float(start)))
    for name, text, unit in model.OUTPUT_SIGNALS:
        variables.append(dict(name=name, causality="output", variability="discrete",
                              description=describe(text, unit), unit=unit, start=None, value=0.0))
    return variables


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


def build(out_dir: Path, cc: str | None = None, version: str = "2.0",
          platforms: Sequence[Platform] | None = None) -> Path:
    """Build ToraSensorNative.fmu (FMI ``version``, for ``platforms``) into out_dir and
    return its path (see fmus.toolkit.native_build.build_native: CompilerNotFound
    without a C compiler)."""
    return build_native(recipe(), out_dir, cc, version, platforms)


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
