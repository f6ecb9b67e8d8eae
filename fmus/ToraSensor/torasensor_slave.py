"""ToraSensor: noise, bias, quantization, delay and low-pass on the nine TORA signals,
as an FMI 2.0 co-simulation slave with direct feedthrough.

A thin shell: the sensor is in torasensor_model.  Outputs are evaluated when read,
from the inputs set at the current communication point; fmi2DoStep commits the point
from its last evaluation (Sensor.advance), even if inputs were set after that read.
"""

import math

from torasensor_model import INPUT_SIGNALS, OUTPUT_DEPENDENCIES, OUTPUT_SIGNALS, Sensor, SensorParameters  # noqa: F401
from torasensor_runtime import (
    CommunicationGrid,
    DefaultExperiment,
    FastRealAccess,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Status,
    Fmi2Variability,
    Real,
    accepted_parameters,
    capture_state,
    current_parameters,
    register_parameters,
    register_signals,
    report,
    restore_variables,
)

INPUTS = [(name, Real, text, unit, start) for name, text, unit, start in INPUT_SIGNALS]
OUTPUTS = [(name, Real, text, unit, 0.0) for name, text, unit in OUTPUT_SIGNALS]
INPUT_NAMES = tuple(name for name, *_ in INPUTS)
OUTPUT_NAMES = tuple(name for name, *_ in OUTPUTS)


class ToraSensor(FastRealAccess, Fmi2Slave):
    """True q, q', q'' in; what a sensor with noise, bias, quantization, delay and low-pass reads out."""

    author = "tora-cosim"
    description = "Sensor for the TORA signals: delay, bias, Gaussian noise (seeded), quantization, low-pass"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_parameters(self, SensorParameters, setter_hook=None)
        register_signals(self, Fmi2Causality.input, INPUTS)
        register_signals(self, Fmi2Causality.output, OUTPUTS, variability=Fmi2Variability.discrete)
        self.prepare_real_access()
        self._input_references = {vr for vr, v in self.vars.items() if v.name in INPUT_NAMES}
        self._sensor = None
        self._evaluated = False  # the outputs reflect the inputs as set now (the model keeps the last read)
        self._grid = CommunicationGrid()

    # -- initialization --------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._grid = CommunicationGrid(start_time)

    def enter_initialization_mode(self):
        self._sensor = None

    def exit_initialization_mode(self):
        params = accepted_parameters(self, SensorParameters)
        self._sensor = Sensor(params)
        self._evaluated = False

    def running(self):
        return self._sensor is not None

    # -- direct feedthrough ---------------------------------------------------------------
    def _inputs(self):
        return [getattr(self, name) for name in INPUT_NAMES]

    def _evaluate(self):
        """Point n's outputs from the inputs set now (before initialization ends: those of
        a sensor made from the current parameters, if they are valid)."""
        sensor = self._sensor
        if sensor is None:
            params = current_parameters(self, SensorParameters)
            if params.problems():
                return
            outputs = Sensor(params).outputs(self._inputs())
        else:
            outputs = sensor.read(self._inputs())  # point n's last evaluation, which doStep commits
        for name, value in zip(OUTPUT_NAMES, outputs):
            setattr(self, name, value)
        self._evaluated = self._sensor is not None

    def _before_read(self):
        if not self._evaluated:
            self._evaluate()

    # Any read evaluates, as in the native twin (its core evaluates before every get):
    # what a doStep commits must not depend on the type of the last value read.
    def get_real(self, vrs):
        self._before_read()
        return super().get_real(vrs)

    def get_integer(self, vrs):
        self._before_read()
        return super().get_integer(vrs)

    def get_boolean(self, vrs):
        self._before_read()
        return super().get_boolean(vrs)

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        if self._evaluated and not self._input_references.isdisjoint(vrs):
            self._evaluated = False  # stale outputs; the last read stays what doStep commits

    # -- stepping ------------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        inputs = self._inputs()
        for name, value in zip(INPUT_NAMES, self._sensor.committed_inputs(inputs)):
            if not math.isfinite(value):
                report(self, f"input {name} = {value!r} is not finite at t = {current_time!r}", Fmi2Status.error)
                return False
        step = self._grid.snap(current_time, step_size)[1]
        if self._sensor.evaluation is None:
            self._evaluate()  # no read at this point: the outputs of the inputs set now
        self._sensor.advance(inputs, step)
        self._evaluated = False
        return True

    # -- FMU state (canGetAndSetFMUstate, canSerializeFMUstate) ------------------------
    def _get_fmu_state(self):
        internal = None
        if self._sensor is not None:
            internal = {"sensor": self._sensor.snapshot(), "evaluated": self._evaluated,
                        "grid": self._grid.snapshot()}
        return capture_state(self, internal)

    def _set_fmu_state(self, state):
        internal = restore_variables(self, state)
        if internal is None:  # a state saved before initialization ended
            self._sensor = None
            self._evaluated = False
            return
        self._sensor = Sensor(current_parameters(self, SensorParameters))
        self._sensor.restore(internal["sensor"])
        self._evaluated = internal["evaluated"]
        self._grid.restore(internal["grid"])
