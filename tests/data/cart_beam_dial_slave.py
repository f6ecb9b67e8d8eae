"""A TORA plant from 'another vendor': plain pythonfmu (none of this project's build
code), other variable names, optionally without accelerations.

The dynamics module ships as ``cbd_dynamics`` (a copy of the project's physics under
another name); the build in tests/integration/test_swapping.py writes WITH_ACCELERATIONS below.
"""

from cbd_dynamics import DormandPrince45, ToraDynamics
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

WITH_ACCELERATIONS = True

NAMES = ["beam_angle", "dial_angle", "cart_position", "beam_rate", "dial_rate", "cart_speed"]
ACCELERATIONS = ["beam_acc", "dial_acc", "cart_acc"]


class CartBeamDial(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass_cart, self.beam_length, self.mass_dial, self.inertia_dial, self.gravity = 5.0, 1.0, 2.0, 6.0, 9.81
        for name in ("mass_cart", "beam_length", "mass_dial", "inertia_dial", "gravity"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.torque_beam = 0.0
        self.register_variable(Real("torque_beam", causality=Fmi2Causality.input))
        for name in NAMES + (ACCELERATIONS if WITH_ACCELERATIONS else []):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self.state = [0.0] * 6
        self.integrator = None

    def exit_initialization_mode(self):
        self.dynamics = ToraDynamics(self.mass_cart, self.beam_length, self.mass_dial, self.inertia_dial, self.gravity)
        self.integrator = DormandPrince45(self.dynamics, 1e-10, 1e-12)
        self.write_outputs()

    def do_step(self, current_time, step_size):
        self.state = self.integrator.advance(self.state, current_time, current_time + step_size, (self.torque_beam, 0.0, 0.0))
        self.write_outputs()
        return True

    def write_outputs(self):
        for name, value in zip(NAMES, self.state):
            setattr(self, name, value)
        if WITH_ACCELERATIONS:
            accelerations = self.dynamics.accelerations(self.state[0], self.state[3], self.torque_beam, 0.0, 0.0)
            for name, value in zip(ACCELERATIONS, accelerations):
                setattr(self, name, value)
