"""The FMI standards' tables of where each call is allowed (FMI 2.0 sections 4.2.4 and
3.2.3, FMI 3.0 section 4), written from the specifications: the native FMUs' glue tables
(fmus/toolkit/native/fmi*_functions.c) and the pythonfmu FMUs' behaviour are checked against them
(tests/fmu/test_native_modes.py, tests/fmu/test_fmi2_modes.py)."""

from __future__ import annotations

ALL = {"instantiated", "initialization", "step", "terminated", "error", "event", "continuous"}
GET = {"initialization", "event", "continuous", "step", "terminated", "error"}
STATES = ALL - {"error"}
BOTH, ME, CS = {"me", "cs"}, {"me"}, {"cs"}
#: call -> (modes it is allowed in, interfaces it belongs to).  The error mode is the
#: one after fmi2Error: values may be read (for debugging), a stored FMU state
#: restored, the instance reset or freed; nothing else.
STANDARD: dict[str, tuple[set[str], set[str]]] = {
    "SetDebugLogging": (ALL, BOTH),
    "FreeInstance": (ALL, BOTH),
    "SetupExperiment": ({"instantiated"}, BOTH),
    "EnterInitializationMode": ({"instantiated"}, BOTH),
    "ExitInitializationMode": ({"initialization"}, BOTH),
    "Terminate": ({"event", "continuous", "step"}, BOTH),
    "Reset": (ALL, BOTH),
    "GetReal": (GET, BOTH),
    "GetInteger": (GET, BOTH),
    "GetBoolean": (GET, BOTH),
    "GetString": (GET, BOTH),
    "SetReal": ({"instantiated", "initialization", "event", "continuous", "step"}, BOTH),
    "SetInteger": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "SetBoolean": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "SetString": ({"instantiated", "initialization", "event", "step"}, BOTH),
    "GetFMUstate": (STATES, BOTH),
    "SetFMUstate": (ALL, BOTH),
    "FreeFMUstate": (ALL, BOTH),
    "SerializedFMUstateSize": (ALL, BOTH),
    "SerializeFMUstate": (ALL, BOTH),
    "DeSerializeFMUstate": (ALL, BOTH),
    "GetDirectionalDerivative": ({"initialization", "event", "continuous", "step", "terminated"}, BOTH),
    "EnterEventMode": ({"event", "continuous"}, ME),
    "NewDiscreteStates": ({"event"}, ME),
    "EnterContinuousTimeMode": ({"event"}, ME),
    "CompletedIntegratorStep": ({"continuous"}, ME),
    "SetTime": ({"event", "continuous"}, ME),
    "SetContinuousStates": ({"continuous"}, ME),
    "GetDerivatives": ({"event", "continuous", "terminated"}, ME),
    "GetEventIndicators": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetContinuousStates": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetNominalsOfContinuousStates": ({"instantiated", "event", "continuous", "terminated"}, ME),
    "SetRealInputDerivatives": ({"instantiated", "initialization", "step"}, CS),
    "GetRealOutputDerivatives": ({"step", "terminated"}, CS),
    "DoStep": ({"step"}, CS),
    "CancelStep": (set(), CS),  # only while a step is pending, and fmi2DoStep never returns fmi2Pending
    "GetStatus": ({"step", "terminated"}, CS),
    "GetRealStatus": ({"step", "terminated"}, CS),
    "GetIntegerStatus": ({"step", "terminated"}, CS),
    "GetBooleanStatus": ({"step", "terminated"}, CS),
    "GetStringStatus": ({"step", "terminated"}, CS),
}
GET3 = ALL
SET_CONTINUOUS = {"instantiated", "initialization", "event", "continuous", "step"}
SET_DISCRETE = {"instantiated", "initialization", "event", "step"}
_TYPES3 = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
           "String", "Binary")
#: FMI 3.0: features these FMUs do not offer (clocks, configuration mode, adjoints,
#: dependencies, scheduled execution) are allowed in no mode.
STANDARD3: dict[str, tuple[set[str], set[str]]] = {
    "SetDebugLogging": (ALL, BOTH),
    "FreeInstance": (ALL, BOTH),
    "EnterInitializationMode": ({"instantiated"}, BOTH),
    "ExitInitializationMode": ({"initialization"}, BOTH),
    "EnterEventMode": ({"continuous"}, ME),
    "Terminate": ({"event", "continuous", "step"}, BOTH),
    "Reset": (ALL, BOTH),
    **{f"Get{t}": (GET3, BOTH) for t in _TYPES3},
    "GetClock": (set(), BOTH),
    **{f"Set{t}": (SET_CONTINUOUS if t in ("Float32", "Float64") else SET_DISCRETE, BOTH) for t in _TYPES3},
    "SetClock": (set(), BOTH),
    "GetNumberOfVariableDependencies": (set(), BOTH),
    "GetVariableDependencies": (set(), BOTH),
    "GetFMUState": (STATES, BOTH),
    "SetFMUState": (ALL, BOTH),
    "FreeFMUState": (ALL, BOTH),
    "SerializedFMUStateSize": (ALL, BOTH),
    "SerializeFMUState": (ALL, BOTH),
    "DeserializeFMUState": (ALL, BOTH),
    "GetDirectionalDerivative": ({"initialization", "event", "continuous", "step", "terminated"}, BOTH),
    "GetAdjointDerivative": (set(), BOTH),
    **{name: (set(), BOTH) for name in (
        "EnterConfigurationMode", "ExitConfigurationMode", "GetIntervalDecimal", "GetIntervalFraction",
        "GetShiftDecimal", "GetShiftFraction", "SetIntervalDecimal", "SetIntervalFraction", "SetShiftDecimal",
        "SetShiftFraction", "EvaluateDiscreteStates")},
    "UpdateDiscreteStates": ({"event"}, ME),
    "EnterContinuousTimeMode": ({"event"}, ME),
    "CompletedIntegratorStep": ({"continuous"}, ME),
    "SetTime": ({"event", "continuous"}, ME),
    "SetContinuousStates": ({"continuous"}, ME),
    "GetContinuousStateDerivatives": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetEventIndicators": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetContinuousStates": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetNominalsOfContinuousStates": ({"initialization", "event", "continuous", "terminated"}, ME),
    "GetNumberOfEventIndicators": (ALL, ME),
    "GetNumberOfContinuousStates": (ALL, ME),
    "EnterStepMode": ({"event"}, CS),  # only with event mode, which these FMUs do not have
    "GetOutputDerivatives": ({"step", "terminated"}, CS),
    "DoStep": ({"step"}, CS),
    "ActivateModelPartition": (set(), BOTH),
}
