"""Build ToraSensorNative.fmu: the TORA sensor in C, with no Python inside.

Its interface is that of the pythonfmu-built ToraSensor.fmu, taken from the same
declarations in ``fmus/ToraSensor/torasensor_model.py`` (``SensorParameters`` and its
field metadata, ``INPUT_SIGNALS``, ``OUTPUT_SIGNALS``, ``OUTPUT_DEPENDENCIES``), never
written twice by hand; the C file's MODEL_VARIABLES table is checked against them
before compiling (``python -m fmus.native_sensor`` prints the table as it must read).
A separate recipe beside fmus/native_build.py's: that module is not changed for it.
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import ModuleType
from typing import Sequence

from orchestrator.compilers import Platform

from .native_build import (
    FMU_FOLDER,
    NativeBuildError,
    NativeFmu,
    build_native,
    describe,
    load_model_module,
    render_variable_table,
)

__all__ = ["MODEL_IDENTIFIER", "SOURCE", "FeedthroughFmu", "build_native_sensor", "model_variables", "sensor_fmu"]

MODEL_IDENTIFIER = "ToraSensorNative"
SOURCE = FMU_FOLDER / MODEL_IDENTIFIER / "torasensor_native.c"
MODEL = FMU_FOLDER / "ToraSensor" / "torasensor_model.py"
_TYPES = {"float": "Real", "int": "Integer"}


@dataclass(frozen=True)
class FeedthroughFmu(NativeFmu):
    """A native FMU whose outputs depend directly on inputs: output -> those inputs
    (written as ModelStructure dependencies by fmus/native_description.py)."""

    dependencies: dict[str, tuple[str, ...]] = field(default_factory=dict)


def load_model() -> ModuleType:
    """torasensor_model.py, the sensor's plain model (parameters, channels)."""
    return load_model_module(MODEL, "_tora_native_build_sensor")


def model_variables(model: ModuleType | None = None) -> list[dict]:
    """The sensor's variables in value-reference order, as ToraSensor.fmu declares them."""
    model = model or load_model()
    defaults = model.SensorParameters()
    variables = []
    for f in fields(model.SensorParameters):
        kind = _TYPES.get(f.type)
        if kind is None:
            raise NativeBuildError(f"SensorParameters.{f.name}: type {f.type} has no FMI type")
        variables.append(dict(name=f.name, type=kind, causality="parameter", variability=f.metadata["variability"],
                              description=describe(f.metadata["description"], f.metadata["unit"]),
                              unit=f.metadata["unit"], start=getattr(defaults, f.name)))
    for name, text, unit, start in model.INPUT_SIGNALS:
        variables.append(dict(name=name, causality="input", variability=None, description=describe(text, unit),
                              unit=unit, start=float(start)))
    for name, text, unit in model.OUTPUT_SIGNALS:
        variables.append(dict(name=name, causality="output", variability="discrete",
                              description=describe(text, unit), unit=unit, start=None, value=0.0))
    return variables


def _sensor() -> FeedthroughFmu:
    model = load_model()
    return FeedthroughFmu(
        MODEL_IDENTIFIER,
        "Sensor for the TORA signals: delay, bias, Gaussian noise (seeded), quantization, low-pass; native C",
        SOURCE,
        "fmus/ToraSensor/torasensor_model.py",
        lambda: model_variables(model),
        dependencies=dict(model.OUTPUT_DEPENDENCIES),
    )


@functools.lru_cache(maxsize=1)
def sensor_fmu() -> FeedthroughFmu:
    """The NativeFmu of the sensor (its definitions are read on first use, not at import)."""
    return _sensor()


def build_native_sensor(out_dir: Path, cc: str | None = None, version: str = "2.0",
                        platforms: Sequence[Platform] | None = None) -> Path:
    """Build ToraSensorNative.fmu (FMI ``version``, for ``platforms``) into out_dir and
    return its path (see fmus.native_build.build_native: CompilerNotFound without a C
    compiler)."""
    return build_native(sensor_fmu(), out_dir, cc, version, platforms)


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
