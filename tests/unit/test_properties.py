"""Property tests: random valid inputs never crash the plant, the controller or the
file readers; the SSGFPT iteration converges from anywhere.  (Truncated archives of the
built FMUs: tests/reliability/test_truncated_archives.py.)"""

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from controller import ControlLaw, ControllerParameters, CycleResult, InputError, Ssgfpt
from orchestrator.fmu_slave import FmuError, read_fmu_description
from orchestrator.ssp import SspError, load_ssp
from tests.plant import DormandPrince45, IntegrationError, PlantParameters, ToraDynamics

positive = st.floats(min_value=0.05, max_value=50.0)
angle = st.floats(min_value=-math.pi, max_value=math.pi)
rate = st.floats(min_value=-20.0, max_value=20.0)
force = st.floats(min_value=-500.0, max_value=500.0)
ssgfpt_parameter = st.floats(min_value=1e-3, max_value=20.0)


def test_plant_never_crashes_on_valid_parameters_and_states():
    """Random valid plants, states and forces: three steps end finite, or in the
    documented IntegrationError naming the time.  That way out must stay rare: an
    integrator that always failed would otherwise pass, so at least 90 % of the
    examples must integrate (all of them did when this test was written)."""
    outcomes: list[bool] = []

    @settings(max_examples=150, deadline=None, database=None)
    @given(M=positive, L=positive, m=positive, Theta=positive, g=st.floats(0.0, 30.0),
           q=st.tuples(angle, angle, st.floats(-10, 10)), dq=st.tuples(rate, rate, rate),
           Q=st.tuples(force, force, force))
    def three_steps(M, L, m, Theta, g, q, dq, Q):
        params = PlantParameters(M=M, L=L, m=m, Theta=Theta, g=g)
        assert params.problems() == []
        dynamics = ToraDynamics.from_parameters(params)
        integrator = DormandPrince45(dynamics, params.rtol, params.atol)
        state = [*q, *dq]
        try:
            for k in range(3):
                state = integrator.advance(state, k * 0.001, (k + 1) * 0.001, Q)
        except IntegrationError as error:  # the documented way to fail: it names the time
            assert "t = " in str(error)
            outcomes.append(False)
            return
        assert all(math.isfinite(v) for v in state)
        assert all(math.isfinite(a) for a in dynamics.accelerations(state[0], state[3], *Q))
        outcomes.append(True)

    three_steps()
    assert len(outcomes) >= 100 and sum(outcomes) >= 0.9 * len(outcomes), (sum(outcomes), len(outcomes))


controller_parameters = st.builds(
    ControllerParameters,
    Lambda=st.floats(0.1, 20.0),
    Kc=ssgfpt_parameter, Dc=ssgfpt_parameter, Jc=ssgfpt_parameter,
    Ac1=st.floats(-5.0, 5.0), Ac2=st.floats(-5.0, 5.0), Ac3=st.floats(-5.0, 5.0),
    slot1=st.floats(0.01, 5.0), slot2=st.floats(0.01, 5.0), slot3=st.floats(0.01, 5.0),
    tau_na=st.floats(0.0, 0.01),
    adaptive=st.booleans(),
    M_a=positive, L_a=positive, m_a=positive, Theta_a=positive, g_a=st.floats(0.0, 30.0),
    response_delay=st.integers(0, 3),
    acc_from_velocity=st.booleans(),
    Q1_max=st.floats(1.0, 1e4),
    qN1_amp=st.floats(-1.0, 1.0), qN2_omega=st.floats(-5.0, 5.0), qN3_phase=angle,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(params=controller_parameters, t0=st.floats(0.0, 100.0),
       measurements=st.lists(st.tuples(angle, angle, st.floats(-10, 10), rate, rate, rate, force, force, force),
                             min_size=1, max_size=12))
def test_controller_never_crashes_on_valid_parameters_and_measurements(params, t0, measurements):
    assume(params.problems() == [])
    law = ControlLaw(params)
    out = CycleResult()
    for k, m in enumerate(measurements):
        law.cycle(t0 + k * 0.001, m[0:3], m[3:6], m[6:9], out)
        assert math.isfinite(out.Q1) and abs(out.Q1) <= params.Q1_max
        assert out.active_axis in (1, 2, 3)
        assert math.isfinite(out.ddq_deformed)


@settings(max_examples=50, deadline=None)
@given(params=controller_parameters, bad=st.sampled_from([math.nan, math.inf, -math.inf]), where=st.integers(0, 8))
def test_controller_names_a_non_finite_measurement(params, bad, where):
    assume(params.problems() == [] and not (params.acc_from_velocity and where >= 6))
    values = [0.1] * 9
    values[where] = bad
    with pytest.raises(InputError, match="is not finite"):
        ControlLaw(params).cycle(0.0, values[0:3], values[3:6], values[6:9], CycleResult())


@settings(max_examples=200, deadline=None)
@given(Kc=ssgfpt_parameter, Dc=ssgfpt_parameter, Jc=ssgfpt_parameter,
       x=st.floats(allow_nan=False, allow_infinity=False))
def test_F_maps_all_of_R_into_R(Kc, Dc, Jc, x):
    value = Ssgfpt(Kc, Dc, Jc).F(x)
    assert math.isfinite(value)


@settings(max_examples=100, deadline=None)
@given(Kc=ssgfpt_parameter, Dc=ssgfpt_parameter, Jc=ssgfpt_parameter,
       start=st.floats(min_value=-1e12, max_value=1e12))
def test_F_iteration_converges_from_any_start(Kc, Dc, Jc, start):
    """F is increasing and bounded: from any start its iterates reach a fixed point in
    a couple of steps; with the unique fixed point our validation demands, it is x*."""
    map_ = Ssgfpt(Kc, Dc, Jc)
    points = map_.fixed_points()
    x = start
    for _ in range(20_000):
        nxt = map_.F(x)
        if abs(nxt - x) <= 1e-12 * max(1.0, abs(x)):
            break
        x = nxt
    assert min(abs(x - p) for p in points) < 1e-6
    if len(points) == 1:
        assert x == pytest.approx(map_.x_star, abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(slope=st.floats(0.05, 5.0), offset=st.floats(-100.0, 100.0), wiggle=st.floats(0.0, 0.9),
       gain=st.floats(0.05, 1.0), desired=st.floats(-50.0, 50.0), start=st.floats(-500.0, 500.0))
def test_deformation_converges_for_monotonic_responses_of_bounded_slope(slope, offset, wiggle, gain, desired, start):
    """The paper's global claim, with the paper's (Kc, Dc, Jc): for f monotonic with
    f' in [slope (1 - wiggle), slope (1 + wiggle)] and |Ac| below 1 / (F'max f'max),
    eq. (2) drives f(r) to the desired value from any start."""
    map_ = Ssgfpt(0.5, 0.6, 0.2)
    f_max = slope * (1 + wiggle)
    F_max = max(map_.F_prime(map_.x_star + 0.01 * i) for i in range(-2000, 2001))

    def response(r):
        return offset + slope * r + wiggle * slope * math.sin(r)  # f' in [s(1-w), s(1+w)]

    ac = -gain / (F_max * f_max)
    r = start
    for _ in range(200_000):
        error = response(r) - desired
        if abs(error) < 1e-8:
            break
        r = map_.deform(ac, response(r), desired, r)
    assert abs(response(r) - desired) < 1e-8


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=4096))
def test_random_bytes_as_fmu_or_ssp_give_one_line_errors(tmp_path, data):
    path = tmp_path / "random.fmu"
    path.write_bytes(data)
    with pytest.raises(FmuError) as fmu_error:
        read_fmu_description(path)
    assert len(str(fmu_error.value).splitlines()) == 1
    with pytest.raises(SspError) as ssp_error:
        load_ssp(path)
    assert len(str(ssp_error.value).splitlines()) == 1
