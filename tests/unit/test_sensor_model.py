"""The sensor model without FMUs (fmus/ToraSensor/torasensor_model.py): the identity,
the noise generator's stream and statistics, quantization, delay, low-pass, refusals."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from tests.sensor_model import NAMES, Sensor, SensorParameters, model, run_sensor

N_CHANNELS = len(NAMES)


def bits(values) -> list[int]:
    return [struct.unpack("<Q", struct.pack("<d", v))[0] for v in values]


def params(**values) -> SensorParameters:
    return SensorParameters(**values)


def test_the_channels_are_the_plants_outputs():
    from tests.plant import physics

    assert [(n, u) for n, _, u in model.CHANNELS] == [(n, u) for n, _, u in physics.OUTPUT_SIGNALS]


def test_the_zero_sensor_is_the_identity_bit_for_bit():
    rng = np.random.default_rng(3)
    rows = [list(rng.normal(size=N_CHANNELS) * 10.0 ** rng.integers(-300, 300, size=N_CHANNELS)) for _ in range(200)]
    rows += [[-0.0] * N_CHANNELS, [0.0, -0.0, 5e-324, -5e-324, 1e308, -1e308, math.pi, -math.e, 1.0]]
    out = run_sensor(Sensor(params()), rows)
    assert [bits(y) for y in out] == [bits(x) for x in rows]


def test_defaults_are_zero_and_valid():
    p = params()
    assert p.problems() == [] and p.seed == 0
    assert all(v == 0 for prefix in ("sigma", "bias", "quantum", "delay", "tau") for v in p.channel(prefix))


# -- the generator ---------------------------------------------------------------------------
U64 = np.uint64


def _mix(z):
    z = (z ^ (z >> U64(30))) * U64(model.MIX1)
    z = (z ^ (z >> U64(27))) * U64(model.MIX2)
    return z ^ (z >> U64(31))


def vector_uniforms(key: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """uniform_pair for n = 0 .. count-1 with numpy's wrapping uint64 arithmetic."""
    n = np.arange(count, dtype=np.uint64)
    with np.errstate(over="ignore"):
        a = _mix(U64(key) + (U64(2) * n + U64(1)) * U64(model.GOLDEN))
        b = _mix(U64(key) + (U64(2) * n + U64(2)) * U64(model.GOLDEN))
    return ((a >> U64(11)) + U64(1)).astype(np.float64) * model.UNIT, (b >> U64(11)).astype(np.float64) * model.UNIT


def test_splitmix64_finalizer_matches_the_published_sequence():
    # SplitMix64 seeded with 0: the first outputs of Vigna's splitmix64.c.
    outputs = [model.mix64((k * model.GOLDEN) & model.MASK) for k in (1, 2, 3)]
    assert outputs == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_streams_differ_per_seed_and_channel():
    keys = {model.stream_key(seed, c) for seed in range(50) for c in range(N_CHANNELS)}
    assert len(keys) == 50 * N_CHANNELS
    first = {model.standard_normal(model.stream_key(seed, c), 0) for seed in range(5) for c in range(N_CHANNELS)}
    assert len(first) == 5 * N_CHANNELS


def test_uniforms_are_in_their_half_open_intervals():
    for key in (0, model.MASK, model.stream_key(3, 4)):
        for n in (0, 1, 2**40):
            u1, u2 = model.uniform_pair(key, n)
            assert 0.0 < u1 <= 1.0 and 0.0 <= u2 < 1.0


@pytest.mark.parametrize("seed", [0, 12345])
def test_noise_statistics_over_a_million_samples_per_channel(seed):
    """Mean and sigma of each channel within 1 % of the set bias and sigma, over the
    stream the model draws (its uniforms checked bit for bit against the vectorized ones)."""
    count = 1_000_000
    p = params(seed=seed, **{f"sigma_{n}": 0.5 * (c + 1) for c, n in enumerate(NAMES)},
               **{f"bias_{n}": 3.0 * (c + 1) for c, n in enumerate(NAMES)})
    sensor = Sensor(p)
    for c in range(N_CHANNELS):
        key = model.stream_key(seed, c)
        u1, u2 = vector_uniforms(key, count)
        for n in range(0, count, 99_991):
            assert model.uniform_pair(key, n) == (u1[n], u2[n])
            z = model.standard_normal(key, n)
            assert z == pytest.approx(np.sqrt(-2.0 * np.log(u1[n])) * np.cos(model.TWO_PI * u2[n]), rel=1e-14)
        values = p.channel("bias")[c] + p.channel("sigma")[c] * (np.sqrt(-2.0 * np.log(u1)) * np.cos(model.TWO_PI * u2))
        assert abs(values.mean() - p.channel("bias")[c]) <= 0.01 * p.channel("bias")[c]
        assert abs(values.std() - p.channel("sigma")[c]) <= 0.01 * p.channel("sigma")[c]
    # and the sensor adds exactly bias + sigma * z(seed, channel, n) to its input
    x = [0.0] * N_CHANNELS
    for n, y in enumerate(run_sensor(sensor, [x] * 50)):
        assert y == [b + s * model.standard_normal(model.stream_key(seed, c), n)
                     for c, (b, s) in enumerate(zip(p.channel("bias"), p.channel("sigma")))]


def test_the_normals_are_gaussian_in_the_tails():
    key = model.stream_key(0, 0)
    u1, u2 = vector_uniforms(key, 1_000_000)
    z = np.sqrt(-2.0 * np.log(u1)) * np.cos(model.TWO_PI * u2)
    # P(|z| > 1) = 0.3173, P(|z| > 2) = 0.0455, P(|z| > 3) = 0.0027
    for limit, expected in ((1.0, 0.31731), (2.0, 0.04550), (3.0, 0.00270)):
        assert abs((np.abs(z) > limit).mean() - expected) < 4 * math.sqrt(expected / 1e6) + 1e-5


# -- quantization, delay, low-pass -------------------------------------------------------
def test_quantization_is_exact_half_even_multiples_of_the_quantum():
    q = 0.25
    sensor = Sensor(params(quantum_q1=q, quantum_dq2=1.0, quantum_ddq3=1e-3))
    rows = [[v, 0.0, 0.0, 0.0, w, 0.0, 0.0, 0.0, v * 1e-3] for v, w in
            [(0.125, 0.5), (0.375, 1.5), (-0.125, -0.5), (-0.375, 2.5), (0.1, -0.3), (1.0, 7.49), (-0.01, -2.5)]]
    out = run_sensor(sensor, rows)
    assert [y[0] for y in out] == [0.0, 0.5, -0.0, -0.5, 0.0, 1.0, -0.0]
    assert bits([out[2][0], out[6][0]]) == bits([-0.0, -0.0])  # the sign survives
    assert [y[4] for y in out] == [0.0, 2.0, -0.0, 2.0, -0.0, 7.0, -2.0]
    for y in out:  # every value a multiple of its quantum
        assert y[0] / q == round(y[0] / q)
        assert y[8] == 1e-3 * round(y[8] / 1e-3)
    assert [y[1] for y in out] == [0.0] * len(rows)


def test_round_half_even_passes_non_finite_values_through():
    assert model.round_half_even(math.inf) == math.inf
    assert math.isnan(model.round_half_even(math.nan))
    assert model.round_half_even(2.5) == 2.0 and model.round_half_even(3.5) == 4.0
    assert model.round_half_even(2.0**60 + 2048.0) == 2.0**60 + 2048.0


@pytest.mark.parametrize("delay", [1, 3, 1000])
def test_delay_is_exact(delay):
    rng = np.random.default_rng(delay)
    rows = [list(rng.normal(size=N_CHANNELS)) for _ in range(delay + 40)]
    out = run_sensor(Sensor(params(delay_dq1=delay, delay_q1=2)), rows)
    for n, y in enumerate(out):
        assert y[3] == rows[max(n - delay, 0)][3]  # before the first sample: x[0]
        assert y[0] == rows[max(n - 2, 0)][0]
        assert y[1:3] + y[4:] == rows[n][1:3] + rows[n][4:]


def test_the_low_pass_follows_its_formula():
    tau, h = 0.02, 0.001
    rng = np.random.default_rng(5)
    rows = [list(rng.normal(size=N_CHANNELS)) for _ in range(300)]
    out = run_sensor(Sensor(params(tau_ddq1=tau, bias_ddq1=0.5)), rows, step=h)
    a = 1.0 - math.exp(-h / tau)
    y = rows[0][6] + 0.5
    assert out[0][6] == y
    for n in range(1, len(rows)):
        y = y + a * (rows[n][6] + 0.5 - y)
        assert out[n][6] == y
    # a step input reaches 1 - e^-1 of its height after tau
    step_out = run_sensor(Sensor(params(tau_q2=tau)), [[0.0] * N_CHANNELS] + [[1.0] * N_CHANNELS] * 20, step=h)
    assert step_out[20][1] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)


def test_outputs_change_nothing_and_commit_moves_on():
    sensor = Sensor(params(sigma_q1=1.0, tau_q1=0.1))
    x = [1.0] * N_CHANNELS
    first = sensor.outputs(x)
    assert sensor.outputs(x) == first and sensor.n == 0
    sensor.commit(x, first, 0.001)
    assert sensor.n == 1 and sensor.outputs(x) != first


def test_a_step_commits_the_last_read_not_the_inputs_set_after_it():
    """Gauss-Seidel with the sensor after the plant: read at n, the inputs of n + 1 set,
    then doStep(t_n). The history sample and the filter state of n are the read ones."""
    values = dict(delay_q1=1, delay_dq1=2, tau_ddq1=0.01, sigma_ddq2=0.1, delay_ddq2=1)
    rows = [[float(k + 1) + 0.125 * c for c in range(N_CHANNELS)] for k in range(8)]
    sensor = Sensor(params(**values))
    first = sensor.read(rows[0])
    sensor.advance(rows[1], 0.001)  # point 0 committed with rows[1] set
    assert sensor.history[0][0] == rows[0][0] and sensor.filtered == first
    read = [first, sensor.read(rows[1])]
    for n in range(1, len(rows) - 1):
        sensor.advance(rows[n + 1], 0.001)
        read.append(sensor.read(rows[n + 1]))
    assert bits(sum(read, [])) == bits(sum(run_sensor(Sensor(params(**values)), rows), []))
    assert read[3][0] == rows[2][0] and read[3][3] == rows[1][3]  # whole steps: d = 1 and d = 2


def test_a_step_without_a_read_commits_the_inputs_set_and_a_read_again_replaces_the_last():
    sensor = Sensor(params(delay_q2=1, tau_q3=0.01))
    sensor.advance([7.0] * N_CHANNELS, 0.001)  # nothing read at point 0: the inputs set are evaluated
    assert sensor.read([1.0] * N_CHANNELS)[1] == 7.0
    sensor.read([2.0] * N_CHANNELS)  # read twice at point 1: the last read counts
    sensor.advance([5.0] * N_CHANNELS, 0.001)
    assert sensor.history[1][0] == 2.0 and sensor.evaluation is None
    assert sensor.read([3.0] * N_CHANNELS)[1] == 2.0


def test_the_last_read_is_part_of_the_snapshot():
    p = params(delay_q1=2, tau_dq2=0.02)
    sensor = Sensor(p)
    run_sensor(sensor, [[0.5] * N_CHANNELS] * 3)
    sensor.read([1.5] * N_CHANNELS)
    copy = Sensor(p)
    copy.restore(sensor.snapshot())
    for s in (sensor, copy):
        s.advance([9.0] * N_CHANNELS, 0.001)
    assert copy.snapshot() == sensor.snapshot() and copy.history[0][1] == 1.5


def test_snapshot_and_restore_continue_the_same_stream():
    p = params(seed=9, sigma_q1=0.1, delay_q2=4, tau_ddq2=0.05, quantum_q3=1e-3, sigma_q3=1e-3)
    rng = np.random.default_rng(1)
    rows = [list(rng.normal(size=N_CHANNELS)) for _ in range(60)]
    whole = run_sensor(Sensor(p), rows)
    first = Sensor(p)
    run_sensor(first, rows[:25])
    copy = Sensor(p)
    copy.restore(first.snapshot())
    assert run_sensor(copy, rows[25:]) == whole[25:]
    assert run_sensor(Sensor(p), rows) == whole  # same seed, same stream


@pytest.mark.parametrize(
    "values, message",
    [
        ({"sigma_q1": -1.0}, "sigma_q1 = -1.0: must be >= 0"),
        ({"quantum_ddq2": -0.1}, "quantum_ddq2 = -0.1: must be >= 0"),
        ({"tau_dq3": -1e-3}, "tau_dq3 = -0.001: must be >= 0"),
        ({"delay_q3": 1001}, "delay_q3 = 1001: must be in 0..1000"),
        ({"delay_q1": -1}, "delay_q1 = -1: must be in 0..1000"),
        ({"seed": -5}, "seed = -5: must be >= 0"),
        ({"bias_q2": math.inf}, "bias_q2 = inf: must be finite"),
        ({"sigma_dq1": math.nan}, "sigma_dq1 = nan: must be finite"),
    ],
)
def test_refusals_name_the_value(values, message):
    assert params(**values).problems() == [message]


def test_boundaries_are_accepted():
    assert params(delay_q1=1000, seed=2**31 - 1, sigma_q1=0.0, tau_q1=1e-300).problems() == []


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_native_model_descriptions_declare_each_outputs_own_input(version):
    from xml.etree import ElementTree

    from fmus.toolkit import native_description
    from fmus.ToraSensorNative.recipe import recipe as sensor_fmu

    fmu = sensor_fmu()
    variables = fmu.variables()
    root = ElementTree.fromstring(native_description.model_description(variables, "token", fmu, version))
    structure = root.find("ModelStructure")
    if version == "2.0":
        outputs = structure.find("Outputs").findall("Unknown")
        named = {variables[int(u.get("index")) - 1]["name"]: variables[int(u.get("dependencies")) - 1]["name"]
                 for u in outputs}
    else:
        outputs = structure.findall("Output")
        named = {variables[int(u.get("valueReference"))]["name"]: variables[int(u.get("dependencies"))]["name"]
                 for u in outputs}
    assert named == {f"{n}_measured": n for n in NAMES}
    assert {u.get("dependenciesKind") for u in outputs} == {"dependent"}
