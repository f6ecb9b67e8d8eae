"""An FMU whose do_step never returns when ``hang`` is 1 (a hung model for timeouts)."""

import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Hanging(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.hang = 0
        self.y = 0.0
        self.register_variable(Integer("hang", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        while self.hang:
            time.sleep(0.05)
        self.y = current_time + step_size
        return True
