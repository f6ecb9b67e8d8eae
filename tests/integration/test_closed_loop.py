"""The closed loop through the built FMUs and the master, against the independent
oracle (tests/oracle.py: scipy DOP853 plant, controller written from docs/design.md),
under both stepping loops; and the paper's effects, against derivations."""

import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrator.api import simulate
from tests import oracle
from tests.helpers import default_nominal, kinematic_law, require_c_kernel, spy_on_loops

STOP = 6.0  # one full rotation of the slots and the start of the next


@pytest.fixture(params=["kernel", "python"])
def loop(request, monkeypatch):
    """Run under the C kernel or the Python loop (ORCHESTRATOR_PURE_PYTHON=1); gives
    (the loop asked for, the list of loops that actually ran)."""
    if request.param == "kernel":
        require_c_kernel()
        monkeypatch.delenv("ORCHESTRATOR_PURE_PYTHON", raising=False)
    else:
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", "1")
    return request.param, spy_on_loops(monkeypatch)


@functools.lru_cache(maxsize=None)
def _cached_oracle(algorithm, overrides):
    return _oracle_frame(algorithm, dict(overrides))


def _oracle_frame(algorithm, overrides, stop=STOP):
    cp, pp = dict(oracle.CONTROLLER_DEFAULTS), dict(oracle.PLANT_DEFAULTS)
    for name, value in overrides.items():
        instance, variable = name.split(".", 1)
        table = cp if instance == "controller" else pp
        table[variable] = oracle.parse_value(table[variable], str(value))
    rows, _ = oracle.simulate(cp, pp, stop, 0.001, algorithm)
    names = ["time"] + [f"controller.{c}" for c in oracle.CTRL_COLS] + [f"plant.{c}" for c in oracle.PLANT_COLS]
    return {name: np.array([float(r[i]) for r in rows]) for i, name in enumerate(names)}


def _compare(ours, reference):
    assert len(ours) == len(reference["time"])
    assert np.array_equal(ours["time"].to_numpy(), reference["time"])
    for name in ("plant.q1", "plant.q2", "plant.q3"):
        assert np.max(np.abs(ours[name].to_numpy() - reference[name])) < 1e-8, name
    assert np.max(np.abs(ours["controller.Q1"].to_numpy() - reference["controller.Q1"])) < 1e-6
    for name in ("controller.active_axis", "controller.adaptivity_on"):
        assert np.array_equal(ours[name].to_numpy(), reference[name]), name


CASES = {
    "default": ("gauss-seidel", {}),
    "jacobi, delay-aware": ("jacobi", {"controller.response_delay": 1}),
    "non-adaptive": ("gauss-seidel", {"controller.adaptive": "false"}),
    "many parameters": (
        "gauss-seidel",
        {
            "controller.Lambda": 5.0,
            "controller.Ac1": -0.5,
            "controller.Ac3": -1.5,
            "controller.slot1": 1.5,
            "controller.slot3": 1.25,
            "controller.tau_na": 0.01,
            "controller.M_a": 6.0,
            "controller.g_a": 12.0,
            "controller.qN1_amp": 0.3,
            "controller.qN2_phase": 0.5,
            "controller.qN3_offset": 0.05,
            "controller.Kc": 0.4,
            "plant.m": 2.2,
            "plant.q1_0": 0.05,
            "plant.dq3_0": 0.02,
        },
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_closed_loop_equals_the_independent_oracle(system_file, case, loop):
    algorithm, overrides = CASES[case]
    wanted, ran = loop
    ours = simulate(system_file, stop_time=STOP, algorithm=algorithm, parameters=overrides)
    assert ran and set(ran) == {wanted}
    _compare(ours, _cached_oracle(algorithm, tuple(sorted(overrides.items()))))


# -- the paper's effects, against closed forms ----------------------------------------------------
H = 0.001
SLOTS = {1: (0, 1999), 2: (2000, 3999), 3: (4000, 4999)}  # first and last cycle of each first slot
WINDOW = round(oracle.CONTROLLER_DEFAULTS["tau_na"] / H)  # cycles of inactive adaptivity at a slot start
LAMBDA = oracle.CONTROLLER_DEFAULTS["Lambda"]


def _error(frame, axis, k):
    """(e, e') at t_k from the run's plant columns and the closed-form nominal motion."""
    qN, dqN = default_nominal(axis, frame["time"].iloc[k])
    return qN - frame[f"plant.q{axis}"].iloc[k], dqN - frame[f"plant.dq{axis}"].iloc[k]


def _model_alone(axis, frame):
    """The slot-end error without adaptation, from the linearized loop.

    At small q1 the exact plant answers the torque of eqs. (5)/(6) with
    q_j'' = f' r - G' q_j (q2 = -q1 from rest, docs/design.md section 1): f' = I_a / I
    (I = mL² - (mL)²/(m+M), I_a likewise with the approximate parameters) and
    G' = (m_a L_a g_a - m L g) / I the gravity the model over-compensates.  With
    r = ddq_des of eq. (8c) the error obeys
        e'' + 2 f' Λ e' + (f' Λ² + G') e = (1 - f') qN'' + G' qN,
    integrated here from the run's state at the slot start.
    """
    c, pl = oracle.CONTROLLER_DEFAULTS, oracle.PLANT_DEFAULTS
    inertia = pl["m"] * pl["L"] ** 2 - (pl["m"] * pl["L"]) ** 2 / (pl["m"] + pl["M"])
    approximate = c["m_a"] * c["L_a"] ** 2 - (c["m_a"] * c["L_a"]) ** 2 / (c["m_a"] + c["M_a"])
    slope, gravity = approximate / inertia, (c["m_a"] * c["L_a"] * c["g_a"] - pl["m"] * pl["L"] * pl["g"]) / inertia
    lam = c["Lambda"]
    amp, omega = c[f"qN{axis}_amp"], c[f"qN{axis}_omega"]

    def rhs(t, y):
        qN, ddqN = amp * math.sin(omega * t), -amp * omega**2 * math.sin(omega * t)
        return [y[1], (1 - slope) * ddqN + gravity * qN - 2 * slope * lam * y[1] - (slope * lam**2 + gravity) * y[0]]

    first, last = SLOTS[axis]
    t0, t1 = frame["time"].iloc[first], frame["time"].iloc[last]
    solution = solve_ivp(rhs, (t0, t1), list(_error(frame, axis, first)), rtol=1e-10, atol=1e-12)
    return solution.y[0, -1]


def test_adaptive_control_realizes_the_kinematic_law_and_the_model_alone_does_not(system_file):
    """The paper's result in miniature (section 4.2: in its own slot each axis is
    "adjusted to track the nominal motion"), against closed forms.

    Adaptive: once the realized acceleration equals the desired one, the error obeys
    eq. (8b), so from its state at the end of the τ_NA window the slot ends at
    kinematic_law(e0, e0', T).  The iteration of eq. (2) makes one step per cycle
    behind a moving solution, so it lags: with contraction 1 + c (docs/design.md,
    "Convergence margin") by about (1 + c)/(-c) cycles of the solution's change,
    which for q1 (r* moves at about G' q1'/f' ≈ 3 rad/s³) leaves an acceleration
    error ≈ 4e-3 rad/s², ≈ 2e-4 rad of error (÷ Λ²), of the order of the law's own
    2e-4 rad; hence the band of a factor 3 around eq. (8b).
    Model alone: the linearized loop of _model_alone, exact to the linearization
    (|q1| ≤ 0.45 rad: sin q1/q1 ≥ 0.96, cos² q1 changes I by < 8 %), so within 10 %.
    The two predictions lie more than two orders of magnitude apart (2e-4 against
    0.1 rad), so neither band admits the other mode.
    """
    adaptive = simulate(system_file, stop_time=STOP)
    for axis, (first, last) in SLOTS.items():
        start = first + WINDOW
        predicted = kinematic_law(*_error(adaptive, axis, start), H * (last - start), LAMBDA)
        measured = _error(adaptive, axis, last)[0]
        assert abs(predicted) / 3 < abs(measured) < 3 * abs(predicted), (axis, measured, predicted)
        assert np.sign(measured) == np.sign(predicted), axis

    alone = simulate(system_file, stop_time=STOP, parameters={"controller.adaptive": False})
    for axis in (1, 2):
        predicted = _model_alone(axis, alone)
        measured = _error(alone, axis, SLOTS[axis][1])[0]
        assert measured == pytest.approx(predicted, rel=0.1), axis


def _pairing_roots(axis, delay):
    """Largest root modulus of the linearized eq. (2) (docs/design.md, "Why the pairing
    matters"), with c = F'(x*) Ac f' computed here from eq. (3) and the model error."""
    c, pl = oracle.CONTROLLER_DEFAULTS, oracle.PLANT_DEFAULTS
    _, derivative = oracle.make_F(c["Kc"], c["Dc"], c["Jc"])
    if axis < 3:
        slope = (c["m_a"] * c["L_a"] ** 2 - (c["m_a"] * c["L_a"]) ** 2 / (c["m_a"] + c["M_a"])) / (
            pl["m"] * pl["L"] ** 2 - (pl["m"] * pl["L"]) ** 2 / (pl["m"] + pl["M"]))
    else:
        slope = c["M_a"] * c["L_a"] / (pl["M"] * pl["L"])
    gain = derivative(oracle.fixed_point(c["Kc"], c["Dc"], c["Jc"])) * c[f"Ac{axis}"] * slope
    # Jacobi, d = 0: z² - z - c = 0; Jacobi, d = 1: z² = 1 + c.
    polynomial = [1.0, -1.0, -gain] if delay == 0 else [1.0, 0.0, -(1.0 + gain)]
    return max(abs(np.roots(polynomial)))


def test_jacobi_with_naive_pairing_chatters(system_file):
    """docs/design.md section 3: under Jacobi, pairing the response with r_{k-1} (d = 0)
    makes the q2 loop's linearization unstable (a root outside the unit circle, found
    here), d = 1 stable; so with d = 0 the deformed input never settles in the q2
    slot: its variation over the slot's second half alone exceeds what the correctly
    paired loop needs for the whole slot (a comparison, no tuned factor)."""
    assert _pairing_roots(2, 0) > 1 > _pairing_roots(2, 1)
    first, last = SLOTS[2]
    variation = {}
    for delay in (0, 1):
        frame = simulate(system_file, stop_time=STOP, algorithm="jacobi", parameters={"controller.response_delay": delay})
        deformed = frame["controller.ddq_deformed"].to_numpy()[1:]  # row k + 1 holds cycle k
        variation[delay] = {
            "second half": np.sum(np.abs(np.diff(deformed[(first + last) // 2:last + 1]))),
            "whole slot": np.sum(np.abs(np.diff(deformed[first + WINDOW:last + 1]))),
        }
    assert variation[0]["second half"] > variation[1]["whole slot"]
