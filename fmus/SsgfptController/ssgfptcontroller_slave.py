"""SsgfptController: SSGFPT adaptive control with rotary time-sharing as an FMI 2.0
co-simulation slave.

A thin shell: the control law is the ``controller`` package of tora-cosim, shipped in
this FMU as ``ssgfptcontroller_law``.
"""

from ssgfptcontroller_law import ControlLaw, ControllerParameters, CycleResult, Ssgfpt
from ssgfptcontroller_support import (
    Boolean,
    CommunicationGrid,
    DefaultExperiment,
    FastRealAccess,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Status,
    Fmi2Variability,
    Integer,
    Real,
    capture_state,
    current_parameters,
    describe,
    refuse,
    register_parameters,
    register_signals,
    report,
    restore_variables,
)

INPUTS = [
    ("q1", Real, "measured beam angle", "rad", 0.0),
    ("q2", Real, "measured dial angle", "rad", 0.0),
    ("q3", Real, "measured cart position", "m", 0.0),
    ("dq1", Real, "measured beam angular velocity", "rad/s", 0.0),
    ("dq2", Real, "measured dial angular velocity", "rad/s", 0.0),
    ("dq3", Real, "measured cart velocity", "m/s", 0.0),
    ("ddq1", Real, "observed beam angular acceleration (the response)", "rad/s2", 0.0),
    ("ddq2", Real, "observed dial angular acceleration (the response)", "rad/s2", 0.0),
    ("ddq3", Real, "observed cart acceleration (the response)", "m/s2", 0.0),
]
OUTPUTS = [
    ("Q1", Real, "control torque, held over the step", "N.m", 0.0),
    ("active_axis", Integer, "axis controlled in this cycle (1: q1, 2: q2, 3: q3)", "", 1),
    ("adaptivity_on", Boolean, "the SSGFPT deformation was applied in this cycle", "", False),
    ("qN1", Real, "nominal q1 at the cycle time", "rad", 0.0),
    ("qN2", Real, "nominal q2 at the cycle time", "rad", 0.0),
    ("qN3", Real, "nominal q3 at the cycle time", "m", 0.0),
    ("ddq_des", Real, "desired acceleration of the active axis, eq. (8c)", "", 0.0),
    ("ddq_deformed", Real, "deformed input r_k of eq. (2)", "", 0.0),
    ("contraction", Real, "observed contraction of the SSGFPT iteration (0: no estimate this cycle)", "", 0.0),
]


class SsgfptController(FastRealAccess, Fmi2Slave):
    """Measurements of q, q', q'' in; one torque Q1 for three coordinates out."""

    author = "tora-cosim"
    description = "SSGFPT adaptive controller with rotary time-sharing, Tar, Bito, Rudas (2016)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_parameters(self, ControllerParameters, setter_hook=self._retune)
        self.x_star = Ssgfpt(self.Kc, self.Dc, self.Jc).x_star
        self.register_variable(
            Real(
                "x_star",
                causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                description=describe("fixed point of the SSGFPT map F, from Kc, Dc, Jc", ""),
            )
        )
        register_signals(self, Fmi2Causality.input, INPUTS)
        register_signals(self, Fmi2Causality.output, OUTPUTS, variability=Fmi2Variability.discrete)
        self.prepare_real_access()
        self._law = None
        self._result = CycleResult()
        self._start_time = 0.0
        self._grid = CommunicationGrid()

    # -- initialization ------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = start_time
        self._grid = CommunicationGrid(start_time)

    def enter_initialization_mode(self):
        self._law = None

    def exit_initialization_mode(self):
        params = current_parameters(self, ControllerParameters)
        problems = params.problems()
        if problems:
            refuse(self, "; ".join(problems))
        self._law = ControlLaw(params)
        self.x_star = self._law.x_star
        self._publish(self._law.initial_outputs(self._start_time))

    def get_real(self, vrs):
        if self._law is None:  # initialization mode: x_star follows Kc, Dc, Jc
            self._preview()
        return super().get_real(vrs)

    def _preview(self):
        params = current_parameters(self, ControllerParameters)
        if not params.problems():
            self.x_star = Ssgfpt(params.Kc, params.Dc, params.Jc).x_star

    def _retune(self, name, value):
        law = self._law
        if law is None:
            return
        params = current_parameters(self, ControllerParameters)
        problems = params.problems()
        if problems:
            setattr(self, name, getattr(law.params, name))
            refuse(self, "; ".join(problems))
        law.params = params
        law.retune()


    def running(self):
        return self._law is not None

    # -- stepping --------------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        law = self._law
        time = self._grid.snap(current_time, step_size)[0]
        try:
            result = law.cycle(
                time,
                (self.q1, self.q2, self.q3),
                (self.dq1, self.dq2, self.dq3),
                (self.ddq1, self.ddq2, self.ddq3),
                self._result,
            )
        except (ArithmeticError, ValueError) as error:  # InputError is a ValueError
            report(self, str(error), Fmi2Status.error)
            return False
        if result.saturated and law.saturation_count == 1:
            report(
                self,
                f"|Q1| saturated at Q1_max = {law.params.Q1_max!r} at t = {current_time!r}"
                " (further saturations are counted, not logged)",
                Fmi2Status.warning,
            )
        self._publish(result)
        return True

    def _publish(self, result):
        self.Q1 = result.Q1
        self.active_axis = result.active_axis
        self.adaptivity_on = result.adaptivity_on
        self.qN1, self.qN2, self.qN3 = result.qN
        self.ddq_des = result.ddq_des
        self.ddq_deformed = result.ddq_deformed
        self.contraction = result.contraction

    # -- FMU state (canGetAndSetFMUstate, canSerializeFMUstate) ------------------------
    def _get_fmu_state(self):
        internal = {
            "start_time": self._start_time,
            "grid": self._grid.snapshot(),
            "law": None if self._law is None else self._law.snapshot(),
        }
        return capture_state(self, internal)

    def _set_fmu_state(self, state):
        internal = restore_variables(self, state)
        self._start_time = internal["start_time"]
        self._grid.restore(internal["grid"])
        if internal["law"] is None:
            self._law = None
            return
        self._law = ControlLaw(current_parameters(self, ControllerParameters))
        self._law.restore(internal["law"])
