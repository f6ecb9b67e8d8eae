"""The SSGFPT controller's FMU interface, declared once (standard library only).

Both controller FMUs read this table: the pythonfmu ``SsgfptController.fmu`` (its slave
script registers these signals; the package ships inside it) and the native
``SsgfptControllerNative.fmu`` (fmus/SsgfptControllerNative/recipe.py writes its model description
from it and checks the C variable table against it).  The parameters are
:class:`controller.parameters.ControllerParameters`.  Each signal is (name, FMI 2.0
type name, description, unit, start value).
"""

from __future__ import annotations

__all__ = ["CALCULATED", "DEFAULT_EXPERIMENT", "DESCRIPTION", "INPUTS", "OUTPUTS"]

DESCRIPTION = "SSGFPT adaptive controller with rotary time-sharing, Tar, Bito, Rudas (2016)"
DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 30.0, "step_size": 0.001}

INPUTS = [
    ("q1", "Real", "measured beam angle", "rad", 0.0),
    ("q2", "Real", "measured dial angle", "rad", 0.0),
    ("q3", "Real", "measured cart position", "m", 0.0),
    ("dq1", "Real", "measured beam angular velocity", "rad/s", 0.0),
    ("dq2", "Real", "measured dial angular velocity", "rad/s", 0.0),
    ("dq3", "Real", "measured cart velocity", "m/s", 0.0),
    ("ddq1", "Real", "observed beam angular acceleration (the response)", "rad/s2", 0.0),
    ("ddq2", "Real", "observed dial angular acceleration (the response)", "rad/s2", 0.0),
    ("ddq3", "Real", "observed cart acceleration (the response)", "m/s2", 0.0),
]
#: Outputs are discrete (they change at communication points only).
OUTPUTS = [
    ("Q1", "Real", "control torque, held over the step", "N.m", 0.0),
    ("active_axis", "Integer", "axis controlled in this cycle (1: q1, 2: q2, 3: q3)", "", 1),
    ("adaptivity_on", "Boolean", "the SSGFPT deformation was applied in this cycle", "", False),
    ("qN1", "Real", "nominal q1 at the cycle time", "rad", 0.0),
    ("qN2", "Real", "nominal q2 at the cycle time", "rad", 0.0),
    ("qN3", "Real", "nominal q3 at the cycle time", "m", 0.0),
    ("ddq_des", "Real", "desired acceleration of the active axis, eq. (8c)", "", 0.0),
    ("ddq_deformed", "Real", "deformed input r_k of eq. (2)", "", 0.0),
    ("contraction", "Real", "observed contraction of the SSGFPT iteration (0: no estimate this cycle)", "", 0.0),
]
#: Calculated parameters (fixed): (name, type, description, unit), after the parameters.
CALCULATED = [
    ("x_star", "Real", "fixed point of the SSGFPT map F, from Kc, Dc, Jc", ""),
]
