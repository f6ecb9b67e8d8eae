"""The native plant driven call by call through fmpy's FMU2Slave, with a logger that keeps
every message (tests/fmu/test_native_plant.py, tests/fmu/test_native_bit_identity.py)."""

from __future__ import annotations

import ctypes
from pathlib import Path

from fmpy import calloc, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
)

OUTPUTS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


class Slave:
    """One FMU2Slave instance with a logger that keeps (status, category, message)."""

    def __init__(self, fmu: Path, unzip_dir: Path, name: str = "plant") -> None:
        self.description = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self.fmu = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=str(unzip_dir),
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)

    def _log(self, env, instance, status, category, message) -> None:
        def decode(text):
            return text.decode("utf-8", "replace") if text else ""

        self.messages.append((status, decode(category), decode(message)))

    def raw(self, function: str, *args) -> int:
        """An FMI function's status, without fmpy raising on errors."""
        return self.fmu._functions[function](self.fmu.component, *args)

    def raw_set(self, name: str, value: float) -> int:
        return self.raw("fmi2SetReal", (ctypes.c_uint * 1)(self.vr[name]), 1, (ctypes.c_double * 1)(value))

    def errors(self) -> list[str]:
        return [text for status, _, text in self.messages if status >= fmi2Error]

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def initialize(self, **values: float) -> None:
        self.fmu.enterInitializationMode()
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def run(self, t0: float, t1: float, h: float = 0.001) -> float:
        k0, k1 = round(t0 / h), round(t1 / h)
        for k in range(k0, k1):
            self.step(k * h, h)
        return k1 * h

    def free(self) -> None:
        self.fmu.freeInstance()
