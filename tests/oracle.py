#!/usr/bin/env python3
"""Independent reference implementation (oracle) of the TORA / SSGFPT closed loop.

Written from the design (docs/design.md) alone, without reading the project's code, to cross-check
the FMU co-simulation (tests/integration/test_closed_loop.py).  Implements sections 1-4 of
the design as plain Python:
  * plant: exact TORA eq. (4), integrated over each communication interval with
    scipy's DOP853 (rtol 1e-12, atol 1e-14), inputs held constant (ZOH);
  * controller: rotary time-sharing + SSGFPT adaptive law, eqs. (2), (3), (5)-(8);
  * master: Gauss-Seidel (controller, then plant) or Jacobi (both, then values move).

Usage:
  python tests/oracle.py --stop-time 30 --step-size 0.001 --algorithm gauss-seidel \
            --set controller.Lambda=5 --set plant.m=2.2 --output out.csv
"""
import argparse
import math
import sys
import time as _time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

EPS_T = 1e-9  # time tolerance [s] for slot boundaries / tau_na window

# --------------------------------------------------------------------------
# Parameters (docs/design.md sections 4-5, defaults = Table 1/2 + default scenario)
# --------------------------------------------------------------------------
PLANT_DEFAULTS = {
    "M": 5.0, "L": 1.0, "m": 2.0, "Theta": 6.0, "g": 9.81,
    "q1_0": 0.0, "q2_0": 0.0, "q3_0": 0.0,
    "dq1_0": 0.0, "dq2_0": 0.0, "dq3_0": 0.0,
    # integrator tolerances of this oracle (tighter than the FMU's defaults)
    "rtol": 1e-12, "atol": 1e-14,
}

CONTROLLER_DEFAULTS = {
    "Lambda": 4.0, "Kc": 0.5, "Dc": 0.6, "Jc": 0.2,
    "Ac1": -0.75, "Ac2": -2.0, "Ac3": -2.0,
    "slot1": 2.0, "slot2": 2.0, "slot3": 1.0,
    "tau_na": 5e-3,
    "adaptive": True,
    "M_a": 7.5, "L_a": 1.5, "m_a": 3.0, "Theta_a": 9.0, "g_a": 14.715,
    "response_delay": 0,
    # qN1 = 0.4 sin(0.8 t), qN2 = -0.3 sin(1.2 t), qN3 = 0.1 sin(0.6 t)
    "qN1_offset": 0.0, "qN1_amp": 0.4, "qN1_omega": 0.8, "qN1_phase": 0.0,
    "qN2_offset": 0.0, "qN2_amp": -0.3, "qN2_omega": 1.2, "qN2_phase": 0.0,
    "qN3_offset": 0.0, "qN3_amp": 0.1, "qN3_omega": 0.6, "qN3_phase": 0.0,
}


def parse_value(default, text):
    """Convert a --set value to the type of the parameter's default."""
    if isinstance(default, bool):
        t = text.strip().lower()
        if t in ("true", "1", "yes", "on"):
            return True
        if t in ("false", "0", "no", "off"):
            return False
        raise ValueError("not a Boolean: %r" % text)
    if isinstance(default, int):
        v = float(text)
        if v != int(v):
            raise ValueError("not an Integer: %r" % text)
        return int(v)
    return float(text)


# --------------------------------------------------------------------------
# Plant: exact TORA, eq. (4)
# --------------------------------------------------------------------------
def tora_accel(q1, dq1, Q1, Q2, Q3, M, L, m, Theta, g):
    """Solve eq. (4) for (q1'', q2'', q3'') in closed form.

    Row 2: Theta (x1 + x2) = Q2                      -> x2 = Q2/Theta - x1
    Row 3: mL cos q1 x1 + (m+M) x3 = Q3 + mL sin q1 dq1^2
                                                     -> x3 = (R3 - b x1)/(m+M)
    Row 1 then gives (mL^2 - b^2/(m+M)) x1 = R1 - Q2 - b R3/(m+M).
    """
    c = math.cos(q1)
    s = math.sin(q1)
    b = m * L * c
    mM = m + M
    R1 = Q1 + m * L * g * s
    R3 = Q3 + m * L * s * dq1 * dq1
    x1 = (R1 - Q2 - b * R3 / mM) / (m * L * L - b * b / mM)
    x2 = Q2 / Theta - x1
    x3 = (R3 - b * x1) / mM
    return x1, x2, x3


def tora_accel_linalg(q1, dq1, Q1, Q2, Q3, M, L, m, Theta, g):
    """Same as tora_accel, by a generic linear solve (used only for self-test)."""
    c, s = math.cos(q1), math.sin(q1)
    A = np.array([[m * L * L + Theta, Theta, m * L * c],
                  [Theta, Theta, 0.0],
                  [m * L * c, 0.0, m + M]])
    rhs = np.array([Q1 + m * L * g * s, Q2, Q3 + m * L * s * dq1 * dq1])
    return np.linalg.solve(A, rhs)


class Plant:
    """ToraPlant: state (q1,q2,q3,dq1,dq2,dq3); outputs q, dq, ddq."""

    def __init__(self, p):
        self.p = p
        self.phys = (p["M"], p["L"], p["m"], p["Theta"], p["g"])
        self.y = np.array([p["q1_0"], p["q2_0"], p["q3_0"],
                           p["dq1_0"], p["dq2_0"], p["dq3_0"]], dtype=float)
        self.Q = (0.0, 0.0, 0.0)  # initial inputs
        self.ddq = tora_accel(self.y[0], self.y[3], *self.Q, *self.phys)

    def rhs(self, t, y, Q1, Q2, Q3):
        a1, a2, a3 = tora_accel(y[0], y[3], Q1, Q2, Q3, *self.phys)
        return [y[3], y[4], y[5], a1, a2, a3]

    def do_step(self, t, h, Q):
        """Integrate over [t, t+h] with inputs Q held constant."""
        sol = solve_ivp(self.rhs, (t, t + h), self.y, method="DOP853",
                        rtol=self.p["rtol"], atol=self.p["atol"], args=tuple(Q))
        if not sol.success:
            raise RuntimeError("plant integration failed at t=%r: %s" % (t, sol.message))
        self.y = sol.y[:, -1].copy()
        self.Q = tuple(Q)
        # accelerations at the end of the step with this step's inputs
        self.ddq = tora_accel(self.y[0], self.y[3], *self.Q, *self.phys)

    def outputs(self):
        y = self.y
        return {"q1": float(y[0]), "q2": float(y[1]), "q3": float(y[2]),
                "dq1": float(y[3]), "dq2": float(y[4]), "dq3": float(y[5]),
                "ddq1": float(self.ddq[0]), "ddq2": float(self.ddq[1]),
                "ddq3": float(self.ddq[2])}


# --------------------------------------------------------------------------
# SSGFPT map, eq. (3)
# --------------------------------------------------------------------------
def make_F(Kc, Dc, Jc):
    half = 0.5 * (Kc + Jc)
    s = 1.0 + half

    def F(x):
        y = math.tanh(x) - Kc                          # g(x)
        return Dc + s * math.atanh((y + half) / s)     # h^{-1}(g(x))

    def dF(x):
        u = (math.tanh(x) - Kc + half) / s
        sech2 = 1.0 - math.tanh(x) ** 2
        return sech2 / (1.0 - u * u)

    return F, dF


def fixed_point(Kc, Dc, Jc):
    """Unique x* with F(x*) = x*, to machine precision."""
    F, dF = make_F(Kc, Dc, Jc)
    # F is bounded: |F(x)| <= |Dc| + s*atanh(max|u|) < B, so F(x)-x changes sign on [-B, B]
    half = 0.5 * (Kc + Jc)
    s = 1.0 + half
    umax = max(abs((1.0 - Kc + half) / s), abs((-1.0 - Kc + half) / s))
    B = abs(Dc) + s * math.atanh(umax) + 1.0
    x = brentq(lambda z: F(z) - z, -B, B, xtol=1e-300, rtol=4 * sys.float_info.epsilon,
               maxiter=500)
    # Newton polish, keep the best candidate (|F(x)-x| minimal)
    best = x
    for _ in range(5):
        x = x - (F(x) - x) / (dF(x) - 1.0)
        if abs(F(x) - x) < abs(F(best) - best):
            best = x
    # also look at neighbouring floats
    for cand in (np.nextafter(best, -np.inf), np.nextafter(best, np.inf)):
        cand = float(cand)
        if abs(F(cand) - cand) < abs(F(best) - best):
            best = cand
    return best


# --------------------------------------------------------------------------
# Controller
# --------------------------------------------------------------------------
class Controller:
    def __init__(self, p, t0):
        self.p = p
        self.F, self.dF = make_F(p["Kc"], p["Dc"], p["Jc"])
        self.x_star = fixed_point(p["Kc"], p["Dc"], p["Jc"])
        self.Ac = (p["Ac1"], p["Ac2"], p["Ac3"])
        self.r_hist = {}   # cycle index -> r_k
        axis, _ = self.axis_and_window(t0)
        # outputs before the first step
        self.out = {"Q1": 0.0, "active_axis": axis, "adaptivity_on": False,
                    "qN1": self.nominal(1, t0)[0], "qN2": self.nominal(2, t0)[0],
                    "qN3": self.nominal(3, t0)[0],
                    "ddq_des": 0.0, "ddq_deformed": 0.0}

    def nominal(self, i, t):
        p = self.p
        off, amp = p["qN%d_offset" % i], p["qN%d_amp" % i]
        om, ph = p["qN%d_omega" % i], p["qN%d_phase" % i]
        a = om * t + ph
        sa, ca = math.sin(a), math.cos(a)
        return off + amp * sa, amp * om * ca, -amp * om * om * sa

    def axis_and_window(self, t):
        """Active axis at t and whether t lies in the first tau_na of its slot."""
        p = self.p
        s1, s2, s3 = p["slot1"], p["slot2"], p["slot3"]
        T = s1 + s2 + s3
        n = math.floor((t + EPS_T) / T)
        pos = t - n * T                      # position in the rotation, >= -EPS_T
        if pos < s1 - EPS_T:
            axis, start = 1, 0.0
        elif pos < s1 + s2 - EPS_T:
            axis, start = 2, s1
        else:
            axis, start = 3, s1 + s2
        in_window = (pos - start) < p["tau_na"] - EPS_T
        return axis, in_window

    def torque(self, axis, q1, dq1, r):
        p = self.p
        M, L, m, g = p["M_a"], p["L_a"], p["m_a"], p["g_a"]
        c, s = math.cos(q1), math.sin(q1)
        if axis == 1:      # eq. (5)
            return ((m * L * L - m * m * L * L * c * c / (m + M)) * r
                    + (m * L) ** 2 * c * s * dq1 * dq1 / (m + M) - m * L * g * s)
        if axis == 2:      # eq. (6)
            return (-(m * L * L - m * m * L * L * c * c / (m + M)) * r
                    + (m * L) ** 2 * c * s * dq1 * dq1 / (m + M) - m * L * g * s)
        # eq. (7)
        return ((-(m + M) * L / c + m * L * c) * r
                + m * L * L * s * dq1 * dq1 / c - m * g * L * s)

    def do_step(self, k, t, u):
        """Control cycle k at t_k = t with inputs u (plant outputs at t_k)."""
        p = self.p
        axis, in_window = self.axis_and_window(t)
        qN, dqN, ddqN = self.nominal(axis, t)
        e = qN - u["q%d" % axis]
        de = dqN - u["dq%d" % axis]
        lam = p["Lambda"]
        ddq_des = ddqN + 2.0 * lam * de + lam * lam * e          # eq. (8c)

        adapt_on = bool(p["adaptive"]) and not in_window
        if adapt_on:
            f = u["ddq%d" % axis]                                # observed response
            j = k - 1 - int(p["response_delay"])
            r_prev = self.r_hist.get(j, 0.0)                     # r of the paired cycle
            xs = self.x_star
            r = self.F(self.Ac[axis - 1] * (f - ddq_des) + xs) + r_prev - xs   # eq. (2)
        else:
            r = ddq_des
        self.r_hist[k] = r
        # keep the history short
        self.r_hist.pop(k - 3 - int(p["response_delay"]), None)

        Q1 = self.torque(axis, u["q1"], u["dq1"], r)
        self.out = {"Q1": Q1, "active_axis": axis, "adaptivity_on": adapt_on,
                    "qN1": self.nominal(1, t)[0], "qN2": self.nominal(2, t)[0],
                    "qN3": self.nominal(3, t)[0],
                    "ddq_des": ddq_des, "ddq_deformed": r}


# --------------------------------------------------------------------------
# Master
# --------------------------------------------------------------------------
CTRL_COLS = ["Q1", "active_axis", "adaptivity_on", "qN1", "qN2", "qN3",
             "ddq_des", "ddq_deformed"]
PLANT_COLS = ["q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3"]


def fmt(v):
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def simulate(cp, pp, stop_time, h, algorithm, t0=0.0, output=None):
    plant = Plant(pp)
    ctrl = Controller(cp, t0)
    n_steps = int(round((stop_time - t0) / h))
    rows = []

    def record(t):
        co, po = ctrl.out, plant.outputs()
        rows.append([t] + [co[c] for c in CTRL_COLS] + [po[c] for c in PLANT_COLS])

    # initialization: Q1 = 0 moves to the plant (already its initial input),
    # plant outputs at t0 are those of the initial state with Q = 0.
    record(t0)
    for k in range(n_steps):
        t = t0 + k * h
        if algorithm == "gauss-seidel":
            ctrl.do_step(k, t, plant.outputs())
            plant.do_step(t, h, (ctrl.out["Q1"], 0.0, 0.0))
        else:  # jacobi: both step with the values at t_k, then values move
            q1_in = ctrl.out["Q1"]          # controller output of cycle k-1 (0 at k=0)
            u = plant.outputs()
            ctrl.do_step(k, t, u)
            plant.do_step(t, h, (q1_in, 0.0, 0.0))
        record(t0 + (k + 1) * h)

    if output:
        with open(output, "w") as fh:
            fh.write(",".join(["time"] + ["controller." + c for c in CTRL_COLS]
                              + ["plant." + c for c in PLANT_COLS]) + "\n")
            for r in rows:
                fh.write(",".join(fmt(v) for v in r) + "\n")
    return rows, ctrl


def summary(rows, ctrl):
    times = np.array([r[0] for r in rows])
    ci = {c: 1 + i for i, c in enumerate(CTRL_COLS)}
    pi = {c: 1 + len(CTRL_COLS) + i for i, c in enumerate(PLANT_COLS)}
    out = {}
    for i in (1, 2, 3):
        q = np.array([r[pi["q%d" % i]] for r in rows])
        qN_t = np.array([ctrl.nominal(i, t)[0] for t in times])   # qN at the row's time
        qN_col = np.array([r[ci["qN%d" % i]] for r in rows])      # CSV column (lags 1 step)
        out["rms%d" % i] = math.sqrt(np.mean((qN_t - q) ** 2))
        out["rms%d_col" % i] = math.sqrt(np.mean((qN_col - q) ** 2))
    Q1 = np.array([r[ci["Q1"]] for r in rows])
    out["tvQ1"] = float(np.sum(np.abs(np.diff(Q1))))
    return out


def selftest():
    rng = np.random.default_rng(1)
    phys = (5.0, 1.0, 2.0, 6.0, 9.81)
    worst = 0.0
    for _ in range(1000):
        q1, dq1 = rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        Q = rng.uniform(-50, 50, 3)
        a = np.array(tora_accel(q1, dq1, *Q, *phys))
        b = tora_accel_linalg(q1, dq1, *Q, *phys)
        worst = max(worst, float(np.max(np.abs(a - b) / (1 + np.abs(b)))))
    print("selftest: closed-form vs linalg accel, max rel diff %.3e" % worst)
    # eq. (5)-(7) with approx = exact params invert the plant for Q2 = Q3 = 0
    cp = dict(CONTROLLER_DEFAULTS, M_a=5.0, L_a=1.0, m_a=2.0, Theta_a=6.0, g_a=9.81)
    c = Controller(cp, 0.0)
    worst = 0.0
    for _ in range(1000):
        q1, dq1, r = rng.uniform(-1.2, 1.2), rng.uniform(-3, 3), rng.uniform(-5, 5)
        for ax in (1, 2, 3):
            Q1 = c.torque(ax, q1, dq1, r)
            a = tora_accel(q1, dq1, Q1, 0.0, 0.0, *phys)
            worst = max(worst, abs(a[ax - 1] - r) / (1 + abs(r)))
    print("selftest: eq.(5)-(7) inverse of exact plant, max rel diff %.3e" % worst)
    xs = fixed_point(0.5, 0.6, 0.2)
    F, dF = make_F(0.5, 0.6, 0.2)
    print("selftest: x* = %r, F(x*)-x* = %.3e, F'(x*) = %.6f" % (xs, F(xs) - xs, dF(xs)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stop-time", type=float, default=30.0)
    ap.add_argument("--start-time", type=float, default=0.0)
    ap.add_argument("--step-size", type=float, default=1e-3)
    ap.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], default="gauss-seidel")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--output", default=None)
    ap.add_argument("--selftest", action="store_true")
    a = ap.parse_args(argv)

    if a.selftest:
        selftest()
        return 0

    cp, pp = dict(CONTROLLER_DEFAULTS), dict(PLANT_DEFAULTS)
    for item in a.set:
        name, _, val = item.partition("=")
        inst, _, var = name.strip().partition(".")
        table = {"controller": cp, "plant": pp}.get(inst)
        if table is None or var not in table:
            ap.error("unknown parameter %r" % name)
        table[var] = parse_value(table[var], val)

    wall = _time.perf_counter()
    rows, ctrl = simulate(cp, pp, a.stop_time, a.step_size, a.algorithm,
                          t0=a.start_time, output=a.output)
    wall = _time.perf_counter() - wall
    s = summary(rows, ctrl)
    print("algorithm=%s  steps=%d  x_star=%r" % (a.algorithm, len(rows) - 1, ctrl.x_star))
    print("RMS(qN_i(t) - q_i(t)), time-aligned:  q1 %.6e  q2 %.6e  q3 %.6e"
          % (s["rms1"], s["rms2"], s["rms3"]))
    print("RMS(controller.qN_i - plant.q_i), CSV rows (qN lags one step):  "
          "q1 %.6e  q2 %.6e  q3 %.6e" % (s["rms1_col"], s["rms2_col"], s["rms3_col"]))
    print("total variation of Q1: %.6e" % s["tvQ1"])
    print("wall time: %.2f s" % wall)
    return 0


if __name__ == "__main__":
    sys.exit(main())
