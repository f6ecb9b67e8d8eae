"""ToraPlant: the exact TORA variant of eq. (4) as an FMI 2.0 co-simulation slave.

A thin shell: the physics and the integrator are in toraplant_physics.
"""

import math

from toraplant_physics import (
    INPUT_SIGNALS,
    OUTPUT_SIGNALS,
    DormandPrince45,
    IntegrationError,
    PlantParameters,
    ToraDynamics,
)
from toraplant_runtime import (
    CommunicationGrid,
    DefaultExperiment,
    FastRealAccess,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Status,
    Real,
    accepted_parameters,
    capture_state,
    current_parameters,
    refuse,
    register_parameters,
    register_signals,
    report,
    restore_variables,
)

INPUTS = [(name, Real, text, unit, start) for name, text, unit, start in INPUT_SIGNALS]
OUTPUTS = [(name, Real, text, unit, 0.0) for name, text, unit in OUTPUT_SIGNALS]


class ToraPlant(FastRealAccess, Fmi2Slave):
    """Cart, beam and dial; generalized forces in, positions, velocities, accelerations out."""

    author = "tora-cosim"
    description = "Exact TORA variant of Tar, Bito, Rudas (2016), eq. (4); Dormand-Prince RK 4(5) inside"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_parameters(self, PlantParameters, setter_hook=self._parameter_changed)
        register_signals(self, Fmi2Causality.input, INPUTS)
        register_signals(self, Fmi2Causality.output, OUTPUTS)
        self.prepare_real_access()
        self._dynamics = None
        self._integrator = None
        self._state = None
        self._grid = CommunicationGrid()

    # -- initialization --------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._grid = CommunicationGrid(start_time)

    def enter_initialization_mode(self):
        self._dynamics = None

    def exit_initialization_mode(self):
        params = accepted_parameters(self, PlantParameters)
        self._dynamics = ToraDynamics.from_parameters(params)
        self._integrator = DormandPrince45(self._dynamics, params.rtol, params.atol)
        self._state = params.initial_state
        self._write_outputs()

    def get_real(self, vrs):
        if self._dynamics is None:  # initialization mode: outputs follow parameters and inputs
            self._outputs_before_run()
        return super().get_real(vrs)

    def _outputs_before_run(self):
        params = current_parameters(self, PlantParameters)
        if params.problems():
            return
        self._state = params.initial_state
        self._write_outputs(ToraDynamics.from_parameters(params))

    def _parameter_changed(self, name, value):
        """rtol or atol set during the run: validate, then hand it to the integrator."""
        if self._integrator is None:
            return
        problems = current_parameters(self, PlantParameters).problems()
        if problems:
            setattr(self, name, getattr(self._integrator, name))
            refuse(self, "; ".join(problems))
        setattr(self._integrator, name, value)


    # -- stepping ------------------------------------------------------------------------
    def running(self):
        return self._integrator is not None

    def do_step(self, current_time, step_size):
        inputs = (self.Q1, self.Q2, self.Q3)
        if not (math.isfinite(inputs[0]) and math.isfinite(inputs[1]) and math.isfinite(inputs[2])):
            report(self, f"non-finite input Q = {inputs!r} at t = {current_time!r}", Fmi2Status.error)
            return False
        time, step = self._grid.snap(current_time, step_size)
        try:
            self._state = self._integrator.advance_by(self._state, step, inputs, time)
            self._write_outputs()
        except IntegrationError as error:
            report(self, str(error), Fmi2Status.error)
            return False
        except (ArithmeticError, ValueError) as error:  # e.g. extreme but valid parameters
            report(self, f"step at t = {current_time!r} failed ({error})", Fmi2Status.error)
            return False
        return True

    def _write_outputs(self, dynamics=None):
        """Outputs from the state, with accelerations for the current inputs."""
        y = self._state
        self.q1, self.q2, self.q3, self.dq1, self.dq2, self.dq3 = y
        self.ddq1, self.ddq2, self.ddq3 = (dynamics or self._dynamics).accelerations(
            y[0], y[3], self.Q1, self.Q2, self.Q3
        )

    # -- FMU state (canGetAndSetFMUstate, canSerializeFMUstate) ------------------------
    def _get_fmu_state(self):
        internal = None
        if self._integrator is not None:
            internal = {
                "state": list(self._state),
                "step_size": self._integrator.step_size,
                "grid": self._grid.snapshot(),
            }
        return capture_state(self, internal)

    def _set_fmu_state(self, state):
        internal = restore_variables(self, state)
        if internal is None:  # a state saved before initialization ended
            self._dynamics = self._integrator = self._state = None
            return
        params = current_parameters(self, PlantParameters)
        self._dynamics = ToraDynamics.from_parameters(params)
        self._integrator = DormandPrince45(self._dynamics, params.rtol, params.atol)
        self._integrator.step_size = internal["step_size"]
        self._state = list(internal["state"])
        self._grid.restore(internal["grid"])
