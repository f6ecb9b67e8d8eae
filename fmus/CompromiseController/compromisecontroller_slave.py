"""CompromiseController: the optimal-compromise controller of the TORA as an FMI 2.0
co-simulation slave, with the interface of SsgfptController.

A thin shell: the control law is the ``controller`` package of tora-cosim
(``controller/compromise.py``), shipped in this FMU as ``compromisecontroller_law``.
"""

from compromisecontroller_law import CompromiseLaw, CompromiseParameters, CompromiseResult, Ssgfpt
from compromisecontroller_runtime import (
    Boolean,
    CommunicationGrid,
    ControllerCycles,
    DefaultExperiment,
    FastRealAccess,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    describe,
    register_parameters,
    register_signals,
)

INPUTS = [
    ("q1", Real, "measured beam angle", "rad", 0.0),
    ("q2", Real, "measured dial angle", "rad", 0.0),
    ("q3", Real, "measured cart position", "m", 0.0),
    ("dq1", Real, "measured beam angular velocity", "rad/s", 0.0),
    ("dq2", Real, "measured dial angular velocity", "rad/s", 0.0),
    ("dq3", Real, "measured cart velocity", "m/s", 0.0),
    ("ddq1", Real, "observed beam angular acceleration (the response)", "rad/s2", 0.0),
    ("ddq2", Real, "observed dial angular acceleration (not used by the law)", "rad/s2", 0.0),
    ("ddq3", Real, "observed cart acceleration (not used by the law)", "m/s2", 0.0),
]
OUTPUTS = [
    ("Q1", Real, "control torque, held over the step", "N.m", 0.0),
    ("active_axis", Integer, "tracked axis: always 1 (q1, towards the compromise target)", "", 1),
    ("adaptivity_on", Boolean, "the SSGFPT deformation was applied in this cycle", "", False),
    ("qN1", Real, "nominal q1 at the cycle time", "rad", 0.0),
    ("qN2", Real, "nominal q2 at the cycle time", "rad", 0.0),
    ("qN3", Real, "nominal q3 at the cycle time", "m", 0.0),
    ("ddq_des", Real, "desired q1 acceleration towards the target, eq. (8c)", "rad/s2", 0.0),
    ("ddq_deformed", Real, "deformed input r_k of eq. (2)", "rad/s2", 0.0),
    ("q1_target", Real, "compromise target of q1 at the cycle time", "rad", 0.0),
]


class CompromiseController(ControllerCycles, FastRealAccess, Fmi2Slave):
    """Measurements of q, q', q'' in; one torque Q1 towards the best compromise out."""

    author = "tora-cosim"
    description = (
        "Optimal-compromise controller of the TORA: tracks the q1 that minimizes the weighted squared "
        "tracking errors under the conservation laws (approximate model, optional SSGFPT)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_parameters(self, CompromiseParameters, setter_hook=self._parameter_changed)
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
        self._result = CompromiseResult()
        self._start_time = 0.0
        self._grid = CommunicationGrid()

    # -- what ControllerCycles needs -----------------------------------------------------
    PARAMETERS = CompromiseParameters

    def make_law(self, params):
        return CompromiseLaw(params, self._start_time)

    def x_star_of(self, params):
        return Ssgfpt(params.Kc, params.Dc, params.Jc).x_star

    def write_outputs(self, result):
        self.Q1 = result.Q1
        self.active_axis = result.active_axis
        self.adaptivity_on = result.adaptivity_on
        self.qN1, self.qN2, self.qN3 = result.qN
        self.ddq_des = result.ddq_des
        self.ddq_deformed = result.ddq_deformed
        self.q1_target = result.q1_target
