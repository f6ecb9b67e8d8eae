"""The optimal-compromise controller: one torque, the q1 that is best for all three goals.

The cost-function approach the paper contrasts its time-sharing with (docs/design.md,
"The compromise controller"): in every cycle the conservation laws, with the momenta
measured in that cycle, predict q2 and q3 as functions of q1; the target is the q1 that
minimizes w1 e1² + w2 e2² + w3 e3² of the predicted errors.  It is tracked like q1 in
a q1 slot of the time-sharing controller: the PD law (8c) on the target, the optional
SSGFPT deformation (2) of its desired acceleration, and the approximate inverse model
(5).  Standard library only: this module ships inside the controller FMUs.
"""

from __future__ import annotations

import math
from collections import deque

from .inverse_models import ApproximateModel
from .law import CycleResult, check_finite, limit_torque
from .parameters import CompromiseParameters
from .schedule import SLOT_TOLERANCE
from .ssgfpt import Ssgfpt
from .tracking import SinusoidalMotion, desired_acceleration

__all__ = ["CompromiseLaw", "CompromiseResult", "CompromiseTarget"]

#: The axis the compromise controller tracks (published as active_axis).
TRACKED_AXIS = 1
#: Grid spacing [rad] of the search for every local minimum when the cost may be
#: non-convex (large w3); two minima closer than this may be seen as one.
SEARCH_SPACING = 0.01
SEARCH_POINTS_MAX = 20_000


class CompromiseTarget:
    """The compromise target of q1 and its first two time derivatives.

    With the momenta measured at t_k (approximate model: c = m L/(m + M)), for
    t = t_k + τ and a candidate q1 = x the conservation laws predict

        q2 = σ2 + v2 τ - x,          σ2 = q1 + q2,         v2 = q1' + q2'
        q3 = σ3 + v3 τ - c sin x,    σ3 = q3 + c sin q1,   v3 = q3' + c cos q1 · q1'

    (all measured at t_k), hence the predicted errors e1 = qN1 - x,
    e2 = qN2 - σ2 - v2 τ + x, e3 = qN3 - σ3 - v3 τ + c sin x.  The target x_T(t)
    minimizes J = Σ w_i e_i²; its derivatives follow from J_x(x_T(t), t) = 0.
    """

    __slots__ = ("weights", "coupling")

    def __init__(self, weights: tuple[float, float, float], coupling: float) -> None:
        self.weights = tuple(float(w) for w in weights)
        self.coupling = float(coupling)

    @classmethod
    def of_model(cls, weights: tuple[float, float, float], model: ApproximateModel) -> CompromiseTarget:
        return cls(weights, model.m * model.L / (model.m + model.M))

    def invariants(self, q: tuple, dq: tuple) -> tuple[float, float, float, float]:
        """(σ2, v2, σ3, v3) of the measured state: positions and rates the momenta fix."""
        c = self.coupling
        return (
            q[0] + q[1],
            dq[0] + dq[1],
            q[2] + c * math.sin(q[0]),
            dq[2] + c * math.cos(q[0]) * dq[0],
        )

    def errors(self, x: float, nominal_positions: tuple, q: tuple, dq: tuple, tau: float = 0.0) -> tuple:
        """The predicted errors (e1, e2, e3) at t_k + τ if q1 were x there."""
        sigma2, v2, sigma3, v3 = self.invariants(q, dq)
        n1, n2, n3 = nominal_positions
        return n1 - x, n2 - sigma2 - v2 * tau + x, n3 - sigma3 - v3 * tau + self.coupling * math.sin(x)

    def cost(self, x: float, nominal_positions: tuple, q: tuple, dq: tuple, tau: float = 0.0) -> float:
        """J(x) = w1 e1² + w2 e2² + w3 e3² of the predicted errors."""
        return sum(w * e * e for w, e in zip(self.weights, self.errors(x, nominal_positions, q, dq, tau)))

    def solve(self, nominal: tuple, q: tuple, dq: tuple) -> tuple[float, float, float]:
        """(x_T, x_T', x_T'') at t_k; ``nominal`` holds (qN_i, qN_i', qN_i'') for i = 1..3."""
        w1, w2, w3 = self.weights
        c = self.coupling
        sigma2, v2, sigma3, v3 = self.invariants(q, dq)
        (n1, d1, a1), (n2, d2, a2), (n3, d3, a3) = nominal
        x = self.minimizer(n1, n2 - sigma2, n3 - sigma3)
        cos_x, sin_x = math.cos(x), math.sin(x)
        e3 = n3 - sigma3 + c * sin_x
        de3 = d3 - v3  # ∂e3/∂t at fixed x
        # G = J_x / 2 = -w1 e1 + w2 e2 + w3 e3 c cos x and its partial derivatives.
        g_x = w1 + w2 + w3 * c * (c * cos_x * cos_x - e3 * sin_x)
        if not g_x > 1e-12 * (w1 + w2):
            return x, 0.0, 0.0  # degenerate minimum: no defined rate of the target
        g_t = -w1 * d1 + w2 * (d2 - v2) + w3 * c * cos_x * de3
        g_xx = -w3 * c * cos_x * (3.0 * c * sin_x + e3)
        g_xt = -w3 * c * sin_x * de3
        g_tt = -w1 * a1 + w2 * a2 + w3 * c * cos_x * a3
        rate = -g_t / g_x
        acceleration = -(g_xx * rate * rate + 2.0 * g_xt * rate + g_tt) / g_x
        return x, rate, acceleration

    def minimizer(self, n1: float, b2: float, b3: float) -> float:
        """argmin of w1 (n1 - x)² + w2 (b2 + x)² + w3 (b3 + c sin x)² (the lowest x on a tie).

        With W = w1 + w2 and x0 the minimizer of the first two terms, the minimum lies
        within R = (|b3| + |c|) sqrt(w3/W) of x0.  If W > w3 |c| (|c| + |b3|), J is
        strictly convex and its one stationary point is found by safeguarded Newton;
        otherwise every local minimum on a grid over [x0 - R, x0 + R] is refined and
        the cheapest one wins.
        """
        w1, w2, w3 = self.weights
        c = self.coupling
        total = w1 + w2
        x0 = (w1 * n1 - w2 * b2) / total
        if w3 == 0.0 or c == 0.0:
            return x0
        radius = (abs(b3) + abs(c)) * math.sqrt(w3 / total)
        lo, hi = x0 - radius, x0 + radius

        def slope(x: float) -> float:  # G(x) = J'(x)/2
            return total * (x - x0) + w3 * c * math.cos(x) * (b3 + c * math.sin(x))

        def curvature(x: float) -> float:  # G'(x)
            return total + w3 * c * (c * math.cos(2.0 * x) - b3 * math.sin(x))

        if total > w3 * abs(c) * (abs(c) + abs(b3)):
            return _safeguarded_newton(slope, curvature, lo, hi, x0)

        def cost(x: float) -> float:
            e3 = b3 + c * math.sin(x)
            return w1 * (n1 - x) ** 2 + w2 * (b2 + x) ** 2 + w3 * e3 * e3

        points = min(SEARCH_POINTS_MAX, max(16, math.ceil((hi - lo) / SEARCH_SPACING)))
        best, best_cost = x0, cost(x0)
        left, left_slope = lo, slope(lo)
        for i in range(1, points + 1):
            right = lo + (hi - lo) * i / points
            right_slope = slope(right)
            if left_slope < 0.0 <= right_slope:
                candidate = _safeguarded_newton(slope, curvature, left, right, 0.5 * (left + right))
                candidate_cost = cost(candidate)
                if candidate_cost < best_cost:
                    best, best_cost = candidate, candidate_cost
            left, left_slope = right, right_slope
        return best


def _safeguarded_newton(slope, curvature, lo: float, hi: float, x: float) -> float:
    """The root of ``slope`` in [lo, hi] where it rises through zero (slope(lo) <= 0 <=
    slope(hi)): Newton steps, bisection whenever a step leaves the bracket."""
    for _ in range(200):
        value = slope(x)
        if value == 0.0:
            return x
        if value < 0.0:
            lo = x
        else:
            hi = x
        derivative = curvature(x)
        step = value / derivative if derivative > 0.0 else math.inf
        candidate = x - step
        if not lo < candidate < hi:
            candidate = 0.5 * (lo + hi)
        if candidate == x or abs(candidate - x) <= 4.0 * math.ulp(x):
            return candidate
        x = candidate
    return x


class CompromiseResult(CycleResult):
    """The outputs of cycle k, plus the compromise target of q1."""

    __slots__ = ("q1_target",)

    def __init__(self) -> None:
        super().__init__()
        self.q1_target = 0.0


class CompromiseLaw:
    """One cycle of the compromise controller at a time (docs/design.md).

    Adaptivity (eq. 2 with gain Ac1 on the q1 response, paired with r_{k-1-d}) is on
    once ``tau_na`` has passed since ``start_time`` and r_{k-1-d} exists; there are no
    slots, so there is no later window of inactive adaptivity.
    """

    def __init__(self, params: CompromiseParameters, start_time: float = 0.0) -> None:
        params.validate()
        self.params = params
        self.start_time = float(start_time)
        self.ssgfpt = Ssgfpt(params.Kc, params.Dc, params.Jc)
        self.nominal = tuple(
            SinusoidalMotion(
                getattr(params, f"qN{i}_offset"),
                getattr(params, f"qN{i}_amp"),
                getattr(params, f"qN{i}_omega"),
                getattr(params, f"qN{i}_phase"),
            )
            for i in (1, 2, 3)
        )
        self.apply_parameters()
        self._inputs_history: deque[float] = deque(maxlen=params.response_delay + 1)
        self.saturation_count = 0

    def apply_parameters(self) -> None:
        """Take over the tunable parameters (weights, gains, approximate model, Q1_max)."""
        p = self.params
        self.model = ApproximateModel(p.M_a, p.L_a, p.m_a, p.Theta_a, p.g_a)
        self.target = CompromiseTarget.of_model((p.w1, p.w2, p.w3), self.model)

    @property
    def x_star(self) -> float:
        return self.ssgfpt.x_star

    def initial_outputs(self, t: float) -> CompromiseResult:
        """Outputs before the first cycle: no torque, the nominal motion at t."""
        result = CompromiseResult()
        result.active_axis = TRACKED_AXIS
        result.qN = tuple(motion.at(t)[0] for motion in self.nominal)
        return result

    def cycle(self, t: float, q: tuple, dq: tuple, ddq: tuple, out: CompromiseResult) -> CompromiseResult:
        """Run cycle k at t = t_k with the measurements at t_k; fill and return ``out``."""
        check_finite(t, q, dq, ddq)
        p = self.params
        nominal = tuple(motion.at(t) for motion in self.nominal)
        target, rate, acceleration = self.target.solve(nominal, q, dq)
        ddq_des = desired_acceleration(p.Lambda, target, rate, acceleration, q[0], dq[0])

        history = self._inputs_history
        adaptivity_on = (
            p.adaptive
            and len(history) == history.maxlen
            and t - self.start_time >= p.tau_na - SLOT_TOLERANCE
        )
        if adaptivity_on:
            r = self.ssgfpt.deform(p.Ac1, ddq[0], ddq_des, history[0])
        else:
            r = ddq_des
        history.append(r)

        torque, saturated = limit_torque(self.model.torque(TRACKED_AXIS, q[0], dq[0], r), p.Q1_max, t, TRACKED_AXIS, q[0])
        self.saturation_count += saturated

        out.Q1 = torque
        out.active_axis = TRACKED_AXIS
        out.adaptivity_on = adaptivity_on
        out.qN = (nominal[0][0], nominal[1][0], nominal[2][0])
        out.ddq_des = ddq_des
        out.ddq_deformed = r
        out.q1_target = target
        out.saturated = saturated
        return out

    def snapshot(self) -> dict:
        """The law's memory, JSON-serializable (for FMU state save and restore)."""
        return {
            "inputs_history": list(self._inputs_history),
            "start_time": self.start_time,
            "saturation_count": self.saturation_count,
        }

    def restore(self, snapshot: dict) -> None:
        self._inputs_history.clear()
        self._inputs_history.extend(snapshot["inputs_history"])
        self.start_time = snapshot["start_time"]
        self.saturation_count = snapshot["saturation_count"]
