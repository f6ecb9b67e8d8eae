"""The exact plant: eq. (4) in closed form, conservation laws, the RK 4(5) integrator."""

import math
import random

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.plant import DormandPrince45, IntegrationError, PlantParameters, ToraDynamics

EXACT = dict(M=5.0, L=1.0, m=2.0, Theta=6.0, g=9.81)


def mass_matrix(q1, M, L, m, Theta, g=None):
    """Eq. (4)'s matrix, written here from the paper (not the plant's code)."""
    return np.array([[m * L**2 + Theta, Theta, m * L * math.cos(q1)],
                     [Theta, Theta, 0.0],
                     [m * L * math.cos(q1), 0.0, m + M]])


def energy(state, M, L, m, Theta, g):
    """Kinetic energy q'ᵀ M(q1) q'/2 plus the potential m g L cos q1, whose
    -dV/dq1 = m L g sin q1 is the force that eq. (4) moves to its left side as
    -mLg sin q1 (q1 = 0 upright): conserved with no generalized forces."""
    dq = np.array(state[3:6])
    return 0.5 * dq @ mass_matrix(state[0], M, L, m, Theta) @ dq + m * g * L * math.cos(state[0])


def test_accelerations_solve_eq_4_for_any_forces():
    rng = random.Random(4)
    for _ in range(300):
        params = {k: rng.uniform(0.2, 10.0) for k in ("M", "L", "m", "Theta")} | {"g": rng.uniform(0, 20)}
        plant = ToraDynamics(**params)
        q1, dq1 = rng.uniform(-math.pi, math.pi), rng.uniform(-5, 5)
        forces = [rng.uniform(-50, 50) for _ in range(3)]
        a = np.array(plant.accelerations(q1, dq1, *forces))
        m, L, g = params["m"], params["L"], params["g"]
        bias = np.array([-m * L * g * math.sin(q1), 0.0, -m * L * math.sin(q1) * dq1**2])
        residual = mass_matrix(q1, **params) @ a + bias - forces
        assert np.max(np.abs(residual)) < 1e-9 * (1 + np.max(np.abs(forces)))


def test_mass_matrix_is_eq_4s_and_symmetric_positive_definite():
    rng = random.Random(1)
    for _ in range(200):
        params = {k: rng.uniform(0.01, 20.0) for k in ("M", "L", "m", "Theta")} | {"g": 9.81}
        q1 = rng.uniform(-10, 10)
        matrix = np.array(ToraDynamics(**params).mass_matrix(q1))
        assert np.allclose(matrix, mass_matrix(q1, **params), rtol=1e-14, atol=0)
        assert np.allclose(matrix, matrix.T)
        assert np.min(np.linalg.eigvalsh(matrix)) > 0


def _free_motion(seconds: float, state, forces=(0.0, 0.0, 0.0), step=0.001):
    plant = ToraDynamics(**EXACT)
    integrator = DormandPrince45(plant, rtol=1e-10, atol=1e-12)
    states = [list(state)]
    for k in range(int(round(seconds / step))):
        states.append(integrator.advance(states[-1], k * step, (k + 1) * step, forces))
    return plant, states


def test_conservation_laws_over_30_s_with_no_torque():
    """Energy, dial momentum and cart momentum, 30 s at 1 ms communication steps."""
    plant, states = _free_motion(30.0, [0.3, 0.1, -0.2, 0.5, 0.2, -0.1])
    m, L, M, Theta = EXACT["m"], EXACT["L"], EXACT["M"], EXACT["Theta"]
    energies = [energy(s, **EXACT) for s in states]
    dial = [Theta * (s[3] + s[4]) for s in states]  # row 2 of eq. (4) with Q2 = 0
    cart = [(m + M) * s[5] + m * L * math.cos(s[0]) * s[3] for s in states]  # row 3 with Q3 = 0
    assert max(abs(e - energies[0]) for e in energies) < 1e-7 * abs(energies[0])
    assert max(abs(d - dial[0]) for d in dial) < 1e-9
    assert max(abs(c - cart[0]) for c in cart) < 1e-9
    assert plant.energy(states[-1]) == pytest.approx(energies[-1], rel=1e-12)  # the plant's own diagnostics agree
    assert plant.dial_momentum(states[-1]) == pytest.approx(dial[-1], abs=1e-12)
    assert plant.cart_momentum(states[-1]) == pytest.approx(cart[-1], abs=1e-12)
    assert max(abs(s[0]) for s in states) > 1.0  # it really moved: the beam fell over


def test_dial_acceleration_is_minus_beam_acceleration_without_dial_torque():
    plant = ToraDynamics(**EXACT)
    a1, a2, _ = plant.accelerations(0.4, -1.0, 3.0, 0.0, 0.0)
    assert a2 == -a1


def test_integrator_matches_scipy_dop853():
    forces = (1.5, 0.2, -0.3)
    start = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant, states = _free_motion(3.0, start, forces)

    def rhs(t, y):
        a1, a2, a3 = plant.accelerations(y[0], y[3], *forces)
        return [y[3], y[4], y[5], a1, a2, a3]

    times = np.arange(len(states)) * 0.001
    reference = solve_ivp(rhs, (0.0, times[-1]), start, method="DOP853", rtol=1e-13, atol=1e-14, t_eval=times)
    assert reference.success
    assert np.max(np.abs(np.array(states) - reference.y.T)) < 1e-8


def test_integrator_lands_on_the_communication_point_whatever_its_step():
    plant = ToraDynamics(**EXACT)
    integrator = DormandPrince45(plant, rtol=1e-10, atol=1e-12)
    integrator.step_size = 0.7  # far larger than the interval: must be shortened
    y_one = integrator.advance([0.2, 0, 0, 0, 0, 0], 0.0, 0.001, (0.0, 0.0, 0.0))
    fine = DormandPrince45(plant, rtol=1e-13, atol=1e-15)
    y_ref = fine.advance([0.2, 0, 0, 0, 0, 0], 0.0, 0.001, (0.0, 0.0, 0.0))
    assert np.allclose(y_one, y_ref, rtol=0, atol=1e-12)


def test_integrator_that_cannot_meet_its_tolerance_reports_the_time():
    plant = ToraDynamics(**EXACT)
    integrator = DormandPrince45(plant, rtol=1e-10, atol=1e-12)
    with pytest.raises(IntegrationError, match="t = 2.5"):
        integrator.advance([0.0] * 6, 2.5, 2.501, (math.inf, 0.0, 0.0))


def test_parameter_problems_name_the_variable():
    problems = PlantParameters(m=-1.0, rtol=0.0, g=math.nan).problems()
    assert problems == ["g = nan: must be finite"]
    problems = PlantParameters(m=-1.0, rtol=0.0).problems()
    assert any(p.startswith("m = -1.0") for p in problems)
    assert any(p.startswith("rtol = 0.0") for p in problems)
    assert PlantParameters().problems() == []
