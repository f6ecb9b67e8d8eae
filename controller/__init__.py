"""SSGFPT adaptive control with rotary time-sharing (Tar, Bito, Rudas 2016), and the
optimal-compromise controller it is contrasted with, plain Python.

Everything in this package uses the standard library only and relative imports, so
the controller FMU can ship it under a module name of its own.
"""

from . import interface
from .compromise import CompromiseLaw, CompromiseResult, CompromiseTarget
from .inverse_models import ApproximateModel
from .law import ControlLaw, CycleResult, InputError
from .parameters import CompromiseParameters, ControllerParameters, ParameterError
from .schedule import SLOT_TOLERANCE, RotarySchedule
from .ssgfpt import Ssgfpt
from .tracking import SinusoidalMotion, desired_acceleration

__all__ = [
    "ApproximateModel",
    "CompromiseLaw",
    "CompromiseParameters",
    "CompromiseResult",
    "CompromiseTarget",
    "ControlLaw",
    "ControllerParameters",
    "CycleResult",
    "InputError",
    "ParameterError",
    "RotarySchedule",
    "SLOT_TOLERANCE",
    "SinusoidalMotion",
    "Ssgfpt",
    "desired_acceleration",
    "interface",
]
