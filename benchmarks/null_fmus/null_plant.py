"""NullPlant: the ToraPlant's interface, no computation (benchmarks only).

3 Real inputs (Q1 Q2 Q3) and 9 Real outputs (q1 q2 q3 dq1 dq2 dq3 ddq1 ddq2 ddq3);
do_step returns True at once.  Built with plain `pythonfmu build` by
benchmarks/run.py.
"""

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

OUTPUTS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


class NullPlant(Fmi2Slave):
    author = "tora-cosim benchmarks"
    description = "Does nothing: the ToraPlant interface for measuring master overhead"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("Q1", "Q2", "Q3"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))

    def do_step(self, current_time, step_size):
        return True
