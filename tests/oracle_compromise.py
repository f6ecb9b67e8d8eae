"""Independent closed loop of the optimal-compromise controller, for the tests.

Written from the equations (docs/design.md, "The compromise controller"), not from
controller/compromise.py: the target is found by brute force (a grid over q1, then
the sign change of dJ/dq1 by scipy's brentq) and its rate and acceleration by
central differences of targets recomputed at t ± δ (the nominal motion there, the
positions the measured momenta predict there).  The plant and SSGFPT map are those of
tests/oracle.py; the master loop is Gauss-Seidel or Jacobi as in design.md section 3.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from tests import oracle

#: Controller parameters of the compromise FMU (the shared ones as in tests/oracle.py).
COMPROMISE_DEFAULTS = {
    "w1": 1.0, "w2": 1.0, "w3": 1.0,
    **{name: oracle.CONTROLLER_DEFAULTS[name] for name in (
        "Lambda", "Kc", "Dc", "Jc", "Ac1", "tau_na", "adaptive", "M_a", "L_a", "m_a", "g_a", "response_delay")},
    **{name: value for name, value in oracle.CONTROLLER_DEFAULTS.items() if name.startswith("qN")},
}
#: Central differences of the target over ±DELTA [s].
DELTA = 1e-3


def predicted_errors(p: dict, x, nominal: tuple, q: tuple, dq: tuple, tau: float):
    """(e1, e2, e3) if q1 were x at t_k + τ, with q2 and q3 from the momenta measured at
    t_k (approximate model); x may be an array."""
    c = p["m_a"] * p["L_a"] / (p["m_a"] + p["M_a"])
    dial = q[0] + q[1] + (dq[0] + dq[1]) * tau  # q1 + q2 moves with the dial momentum / Θ
    cart = q[2] + c * math.sin(q[0]) + (dq[2] + c * math.cos(q[0]) * dq[0]) * tau  # ((m+M) q3 + mL sin q1)/(m+M)
    return nominal[0] - x, nominal[1] - (dial - x), nominal[2] - (cart - c * np.sin(x))


def predicted_cost(p: dict, x, nominal: tuple, q: tuple, dq: tuple, tau: float = 0.0):
    """J = w1 e1² + w2 e2² + w3 e3² of the predicted errors."""
    e1, e2, e3 = predicted_errors(p, x, nominal, q, dq, tau)
    return p["w1"] * e1 * e1 + p["w2"] * e2 * e2 + p["w3"] * e3 * e3


def cost_slope(p: dict, x: float, nominal: tuple, q: tuple, dq: tuple, tau: float = 0.0) -> float:
    """dJ/dx: de1/dx = -1, de2/dx = 1, de3/dx = c cos x."""
    c = p["m_a"] * p["L_a"] / (p["m_a"] + p["M_a"])
    e1, e2, e3 = predicted_errors(p, x, nominal, q, dq, tau)
    return 2.0 * (-p["w1"] * e1 + p["w2"] * e2 + p["w3"] * e3 * c * math.cos(x))


def grid_target(p: dict, nominal: tuple, q: tuple, dq: tuple, tau: float, lo: float, hi: float, points: int):
    """The grid point of least cost in [lo, hi], and the grid."""
    grid = np.linspace(lo, hi, points)
    return float(grid[int(np.argmin(predicted_cost(p, grid, nominal, q, dq, tau)))]), grid


def brute_force_target(p: dict, nominal: tuple, q: tuple, dq: tuple, tau: float = 0.0, span: float = 1.0) -> float:
    """argmin of J over q1 in q1 ± span: a grid, then the sign change of dJ/dx beside
    the best grid point, by brentq."""
    best, grid = grid_target(p, nominal, q, dq, tau, q[0] - span, q[0] + span, 4001)
    spacing = grid[1] - grid[0]
    return brentq(lambda x: cost_slope(p, x, nominal, q, dq, tau), best - spacing, best + spacing,
                  xtol=1e-15, rtol=8.9e-16)


class CompromiseOracle:
    """The compromise controller, cycle by cycle (the outputs named as the FMU's)."""

    def __init__(self, p: dict, t0: float = 0.0) -> None:
        self.p = p
        self.t0 = t0
        self.F, _ = oracle.make_F(p["Kc"], p["Dc"], p["Jc"])
        self.x_star = oracle.fixed_point(p["Kc"], p["Dc"], p["Jc"])
        self.history = {}
        self.positions = oracle.Controller(dict(oracle.CONTROLLER_DEFAULTS, **{
            k: v for k, v in p.items() if k.startswith("qN")}), t0)
        self.out = {"Q1": 0.0, "qN1": self.positions.nominal(1, t0)[0], "qN2": self.positions.nominal(2, t0)[0],
                    "qN3": self.positions.nominal(3, t0)[0], "ddq_des": 0.0, "ddq_deformed": 0.0,
                    "q1_target": 0.0, "adaptivity_on": False}

    def target_at(self, t: float, tau: float, q: tuple, dq: tuple) -> float:
        nominal = tuple(self.positions.nominal(i, t + tau)[0] for i in (1, 2, 3))
        return brute_force_target(self.p, nominal, q, dq, tau)

    def do_step(self, k: int, t: float, u: dict) -> None:
        p = self.p
        q = (u["q1"], u["q2"], u["q3"])
        dq = (u["dq1"], u["dq2"], u["dq3"])
        before, now, after = (self.target_at(t, tau, q, dq) for tau in (-DELTA, 0.0, DELTA))
        rate = (after - before) / (2 * DELTA)
        acceleration = (after - 2 * now + before) / (DELTA * DELTA)
        lam = p["Lambda"]
        ddq_des = acceleration + 2 * lam * (rate - dq[0]) + lam * lam * (now - q[0])
        paired = k - 1 - int(p["response_delay"])
        adaptivity_on = bool(p["adaptive"]) and paired in self.history and t - self.t0 >= p["tau_na"] - 1e-9
        if adaptivity_on:
            r = self.F(p["Ac1"] * (u["ddq1"] - ddq_des) + self.x_star) + self.history[paired] - self.x_star
        else:
            r = ddq_des
        self.history[k] = r
        self.history.pop(paired - 2, None)
        m, M, L, g = p["m_a"], p["M_a"], p["L_a"], p["g_a"]
        c, s = math.cos(q[0]), math.sin(q[0])
        torque = (m * L * L - (m * L * c) ** 2 / (m + M)) * r + (m * L) ** 2 * c * s * dq[0] ** 2 / (m + M) - m * L * g * s
        self.out = {"Q1": torque, **{f"qN{i}": self.positions.nominal(i, t)[0] for i in (1, 2, 3)},
                    "ddq_des": ddq_des, "ddq_deformed": r, "q1_target": now, "adaptivity_on": adaptivity_on}


def simulate(overrides: dict, stop_time: float, step: float = 0.001, algorithm: str = "gauss-seidel") -> dict:
    """The closed loop with the exact plant; ``overrides`` as "instance.variable": value;
    returns column name -> array, rows as the master's."""
    tables = {"controller": dict(COMPROMISE_DEFAULTS), "plant": dict(oracle.PLANT_DEFAULTS)}
    for name, value in overrides.items():
        instance, variable = name.split(".", 1)
        tables[instance][variable] = oracle.parse_value(tables[instance][variable], str(value))
    p = tables["controller"]
    plant = oracle.Plant(tables["plant"])
    controller = CompromiseOracle(p)
    rows = []

    def record(t):
        rows.append({"time": t, **{f"controller.{k}": v for k, v in controller.out.items()},
                     **{f"plant.{k}": v for k, v in plant.outputs().items()}})

    record(0.0)
    for k in range(int(round(stop_time / step))):
        t = k * step
        previous_torque = controller.out["Q1"]
        controller.do_step(k, t, plant.outputs())
        plant.do_step(t, step, (controller.out["Q1"] if algorithm == "gauss-seidel" else previous_torque, 0.0, 0.0))
        record((k + 1) * step)
    return {name: np.array([float(row[name]) for row in rows]) for name in rows[0]}
