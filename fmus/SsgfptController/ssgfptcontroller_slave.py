"""SsgfptController: SSGFPT adaptive control with rotary time-sharing as an FMI 2.0
co-simulation slave.

A thin shell: the control law is the ``controller`` package of tora-cosim, shipped in
this FMU as ``ssgfptcontroller_law``.
"""

from ssgfptcontroller_law import ControlLaw, ControllerParameters, CycleResult, Ssgfpt, interface
from ssgfptcontroller_runtime import (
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

# The interface is declared once, in the law's package (controller/interface.py), for
# this FMU and for SsgfptControllerNative.fmu alike.
_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
INPUTS = [(name, _TYPES[kind], text, unit, start) for name, kind, text, unit, start in interface.INPUTS]
OUTPUTS = [(name, _TYPES[kind], text, unit, start) for name, kind, text, unit, start in interface.OUTPUTS]
(_X_STAR_NAME, _X_STAR_TYPE, _X_STAR_TEXT, _X_STAR_UNIT), = interface.CALCULATED


class SsgfptController(ControllerCycles, FastRealAccess, Fmi2Slave):
    """Measurements of q, q', q'' in; one torque Q1 for three coordinates out."""

    author = "tora-cosim"
    description = interface.DESCRIPTION
    default_experiment = DefaultExperiment(**interface.DEFAULT_EXPERIMENT)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_parameters(self, ControllerParameters, setter_hook=self._parameter_changed)
        self.x_star = Ssgfpt(self.Kc, self.Dc, self.Jc).x_star
        self.register_variable(
            _TYPES[_X_STAR_TYPE](
                _X_STAR_NAME,
                causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                description=describe(_X_STAR_TEXT, _X_STAR_UNIT),
            )
        )
        register_signals(self, Fmi2Causality.input, INPUTS)
        register_signals(self, Fmi2Causality.output, OUTPUTS, variability=Fmi2Variability.discrete)
        self.prepare_real_access()
        self._law = None
        self._result = CycleResult()
        self._start_time = 0.0
        self._grid = CommunicationGrid()

    # -- what ControllerCycles needs -----------------------------------------------------
    PARAMETERS = ControllerParameters

    def make_law(self, params):
        return ControlLaw(params)

    def x_star_of(self, params):
        return Ssgfpt(params.Kc, params.Dc, params.Jc).x_star

    def write_outputs(self, result):
        self.Q1 = result.Q1
        self.active_axis = result.active_axis
        self.adaptivity_on = result.adaptivity_on
        self.qN1, self.qN2, self.qN3 = result.qN
        self.ddq_des = result.ddq_des
        self.ddq_deformed = result.ddq_deformed
        self.contraction = result.contraction
