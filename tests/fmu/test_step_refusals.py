"""A communication step whose time or size is not finite, or whose size is negative, is
refused by every FMU of the build, FMI 2.0 and 3.0, pythonfmu and native alike: an error
status and one log line that names the step (the loader shim checks it for the pythonfmu
FMUs, fmus/toolkit/native/instance.c for the native ones)."""

from __future__ import annotations

import math

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

FMI2_MODELS = ["ToraPlant", "SsgfptController", "CompromiseController", "ToraSensor",
               "ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative"]
FMI3_MODELS = ["ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative"]
BAD_STEPS = [(0.0, -0.001), (0.0, math.nan), (math.inf, 0.001)]


def _fmu2(path, messages):
    description = read_model_description(str(path))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="probe")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: messages.append((status, message.decode())))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    return fmu, callbacks


def _fmu3(path, messages):
    description = read_model_description(str(path))
    fmu = FMU3Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="probe")
    fmu.instantiate(loggingOn=True,
                    logMessage=lambda env, status, category, message: messages.append((status, message.decode())))
    return fmu, None


@pytest.mark.parametrize("time, step", BAD_STEPS)
@pytest.mark.parametrize("version, model", [("2.0", m) for m in FMI2_MODELS] + [("3.0", m) for m in FMI3_MODELS])
def test_a_step_that_is_negative_or_not_finite_is_an_error_with_one_line(built, version, model, time, step):
    path = built / f"{model}.fmu" if version == "2.0" else built / "fmi3" / f"{model}.fmu"
    messages: list[tuple[int, str]] = []
    fmu, keep = (_fmu2 if version == "2.0" else _fmu3)(path, messages)
    try:
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        before = len(messages)
        with pytest.raises(Exception) as failure:
            fmu.doStep(currentCommunicationPoint=time, communicationStepSize=step)
        assert "status 3 (error)" in str(failure.value), failure.value
        said = messages[before:]
        assert len(said) == 1 and said[0][0] == 3, said  # fmi2Error / fmi3Error
        assert "the communication step from t = " in said[0][1] and "is refused" in said[0][1], said
    finally:
        fmu.freeInstance()
    del keep


def test_a_step_of_zero_is_taken(built):
    """Zero is no step, not a wrong one: the plants keep their state (both families)."""
    for model in ("ToraPlant", "ToraPlantNative"):
        messages: list[tuple[int, str]] = []
        fmu, keep = _fmu2(built / f"{model}.fmu", messages)
        try:
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0)
            assert [m for m in messages if m[0] >= 3] == []
        finally:
            fmu.freeInstance()
        del keep
