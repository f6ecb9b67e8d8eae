"""NullController: the SsgfptController's interface, no computation (benchmarks only).

9 Real inputs (q1 q2 q3 dq1 dq2 dq3 ddq1 ddq2 ddq3) and 8 outputs (Q1, active_axis
Integer, adaptivity_on Boolean, qN1 qN2 qN3 ddq_des ddq_deformed), in the real
controller's order; do_step returns True at once.  Built with plain `pythonfmu build`
by benchmarks/run.py.
"""

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

INPUTS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


class NullController(Fmi2Slave):
    author = "tora-cosim benchmarks"
    description = "Does nothing: the SsgfptController interface for measuring master overhead"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        discrete = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)
        self.Q1 = 0.0
        self.register_variable(Real("Q1", **discrete))
        self.active_axis = 1
        self.register_variable(Integer("active_axis", **discrete))
        self.adaptivity_on = False
        self.register_variable(Boolean("adaptivity_on", **discrete))
        for name in ("qN1", "qN2", "qN3", "ddq_des", "ddq_deformed"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, **discrete))

    def do_step(self, current_time, step_size):
        return True
