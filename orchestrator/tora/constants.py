"""The application's constants, each defined once: the default experiment, the
default system's names, the modes and axes of the paper's experiment and their units."""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "ACCELERATION_UNITS",
    "AXES",
    "DEFAULT_BUILD_DIR",
    "DEFAULT_STEP_SIZE",
    "DEFAULT_STOP_TIME",
    "GENERATION_TOOL",
    "INSTANCE_OF_MODEL",
    "JACOBI_PARAMETER_SET",
    "MODES",
    "MODE_PARAMETER",
    "NATIVE_INSTANCE_OF_MODEL",
    "NATIVE_SYSTEM_FILE",
    "PARAMETER_SET_ANNOTATION",
    "SYSTEM_FILE",
    "UNITS",
]

#: Where ``tora-cosim build`` writes: a folder of its own, not setuptools' ``build/``.
DEFAULT_BUILD_DIR = Path("out")
SYSTEM_FILE = "ToraClosedLoop.ssp"
#: The paper's control cycle (1 ms) and six rotations of the (2, 2, 1) s slots.
DEFAULT_STEP_SIZE = 0.001
DEFAULT_STOP_TIME = 30.0
#: Named parameter set for Jacobi masters (Q1 lags one step: response_delay = 1).
JACOBI_PARAMETER_SET = "jacobi"
#: What the SSP files we write say made them, and the annotation type of their named sets
#: (docs/other-tools.md: what other masters do with it).
GENERATION_TOOL = "tora-cosim"
PARAMETER_SET_ANNOTATION = "org.tora-cosim.parameter-set"

#: FMU model name -> instance name in the default system (stepping order).
INSTANCE_OF_MODEL = {"SsgfptController": "controller", "ToraPlant": "plant"}
#: The same closed loop of the native (C) FMUs, where a C compiler built them.
NATIVE_SYSTEM_FILE = "ToraClosedLoopNative.ssp"
NATIVE_INSTANCE_OF_MODEL = {"SsgfptControllerNative": "controller", "ToraPlantNative": "plant"}

#: The experiment's modes: name -> value of MODE_PARAMETER.
MODE_PARAMETER = "controller.adaptive"
MODES = {"non_adaptive": False, "adaptive": True}

#: The tracked coordinates and their units (q1 beam angle, q2 dial angle, q3 cart).
AXES = (1, 2, 3)
UNITS = {1: "rad", 2: "rad", 3: "m"}
ACCELERATION_UNITS = {1: "rad/s²", 2: "rad/s²", 3: "m/s²"}
