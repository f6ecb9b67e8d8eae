"""The sensed closed loop (orchestrator/tora/sensed.py): plant -> ToraSensor ->
controller.  A zero-noise sensor gives the two-FMU loop bit for bit under
Gauss-Seidel and Jacobi (the master's feedthrough rule); a noisy one is the same
run after run, in the native twin, and after a checkpoint and restore; the delay
parameter sets delay what the controller reads by whole steps."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.feedthrough import declares_feedthrough
from orchestrator.fmu_slave import read_fmu_description
from orchestrator.observers import Recorder
from orchestrator.tora import api
from orchestrator.tora.sensed import (
    CHANNELS,
    NATIVE_SENSED_SYSTEM_FILE,
    SENSED_SYSTEM_FILE,
    delay_set_name,
)
from orchestrator.tora.system import default_system

STOP = 1.5
NOISE = {f"sensor.sigma_{name}": sigma for name, sigma in
         (("q1", 1e-4), ("q2", 1e-4), ("dq1", 1e-3), ("ddq1", 0.1), ("ddq2", 0.1), ("ddq3", 0.1))}
SETTINGS = {"gauss-seidel": {}, "jacobi": {"parameter_set": "jacobi"}}


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


def loop_columns(frame):
    return frame[[c for c in frame.columns if not c.startswith("sensor.")]]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_zero_noise_sensor_gives_the_two_fmu_loop_bit_for_bit(built, algorithm):
    two = api.simulate(built / "ToraClosedLoop.ssp", stop_time=STOP, algorithm=algorithm, **SETTINGS[algorithm])
    sensed = api.simulate(built / SENSED_SYSTEM_FILE, stop_time=STOP, algorithm=algorithm, **SETTINGS[algorithm])
    assert list(loop_columns(sensed).columns) == list(two.columns)
    assert same_bits(loop_columns(sensed).to_numpy(), two.to_numpy())
    # the loop did something (the controller saw accelerations through the sensor)
    assert sensed["controller.adaptivity_on"].sum() > 100 and np.abs(sensed["controller.Q1"]).max() > 1.0


def test_every_system_file_is_written_as_the_applications(built):
    """One shape for the closed loops and the sensed loops (orchestrator/tora/application_system.py):
    the same generation tool and parameter-set annotation in each SystemStructure.ssd."""
    import zipfile

    from orchestrator.tora.constants import GENERATION_TOOL, PARAMETER_SET_ANNOTATION

    files = sorted(built.glob("*.ssp")) + sorted((built / "fmi3").glob("*.ssp"))
    assert {SENSED_SYSTEM_FILE, NATIVE_SENSED_SYSTEM_FILE, "ToraClosedLoop.ssp"} <= {f.name for f in files}
    for file in files:
        ssd = zipfile.ZipFile(file).read("SystemStructure.ssd").decode()
        assert f'generationTool="{GENERATION_TOOL}"' in ssd, file.name
        assert f'type="{PARAMETER_SET_ANNOTATION}"' in ssd, file.name


def test_only_the_sensor_declares_feedthrough(built):
    for fmu in sorted(built.glob("*.fmu")) + sorted((built / "fmi3").glob("*.fmu")):
        expected = fmu.stem.startswith("ToraSensor")
        assert declares_feedthrough(read_fmu_description(fmu)) == expected, fmu.name


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_same_seed_gives_the_same_noisy_run_twice(built, algorithm):
    runs = [api.simulate(built / SENSED_SYSTEM_FILE, stop_time=STOP, algorithm=algorithm,
                         parameters={**NOISE, "sensor.seed": seed}, **SETTINGS[algorithm]) for seed in (7, 7, 8)]
    assert same_bits(runs[0].to_numpy(), runs[1].to_numpy())
    assert not same_bits(runs[0].to_numpy(), runs[2].to_numpy())  # the noise is there and follows the seed
    noise = runs[0]["sensor.ddq2_measured"] - runs[0]["plant.ddq2"]
    assert 0.05 < noise.std() < 0.2


def test_the_native_twin_gives_the_pythonfmu_run_bit_for_bit(built):
    native = built / NATIVE_SENSED_SYSTEM_FILE
    assert native.exists(), "the all-native sensed system was not built (a C compiler is present in CI)"
    for algorithm in ("gauss-seidel", "jacobi"):
        runs = [api.simulate(system, stop_time=STOP, algorithm=algorithm, parameters={**NOISE, "sensor.seed": 3},
                             **SETTINGS[algorithm]) for system in (built / SENSED_SYSTEM_FILE, native)]
        assert list(runs[0].columns) == list(runs[1].columns)
        assert same_bits(runs[0].to_numpy(), runs[1].to_numpy()), algorithm


@pytest.mark.parametrize("system", [SENSED_SYSTEM_FILE, NATIVE_SENSED_SYSTEM_FILE])
def test_a_checkpoint_and_restore_mid_run_gives_the_same_noisy_run(built, system):
    def run():
        recorder = Recorder()
        with api.prepared_system(built / system, stop_time=STOP, parameters={**NOISE, "sensor.seed": 5}) as p:
            with api.open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=STOP,
                                    step_size=0.001, observers=[recorder]) as execution:
                execution.initialize()
                execution.run_until(600)
                saved = execution.checkpoint()
                execution.run_until(1_000)
                first = recorder.array[601:1_001].copy()
                execution.restore(saved)
                execution.run_until(1_000)
                execution.release(saved)
                return first, recorder.array[1_001:].copy()

    first, again = run()
    assert same_bits(first, again)


def test_the_jacobi_delay_set_delays_what_the_controller_reads_by_whole_steps(built):
    for delay in (1, 2):
        frame = api.simulate(built / SENSED_SYSTEM_FILE, stop_time=0.3, algorithm="jacobi",
                             parameter_set=delay_set_name(delay, jacobi=True))
        for name in CHANNELS:
            measured, true = frame[f"sensor.{name}_measured"].to_numpy(), frame[f"plant.{name}"].to_numpy()
            assert same_bits(measured[delay:], true[:-delay]), (delay, name)


@pytest.mark.parametrize("system", [SENSED_SYSTEM_FILE, NATIVE_SENSED_SYSTEM_FILE])
def test_the_gauss_seidel_delay_set_delays_what_the_controller_reads_by_whole_steps(built, system):
    """The sensor steps after the plant, which has set the inputs of point n + 1 before
    the sensor's doStep(t_n): the step commits the sample read at n all the same."""
    for delay in (1, 2):
        frame = api.simulate(built / system, stop_time=0.3, algorithm="gauss-seidel",
                             parameter_set=delay_set_name(delay))
        for name in CHANNELS:
            measured, true = frame[f"sensor.{name}_measured"].to_numpy(), frame[f"plant.{name}"].to_numpy()
            assert same_bits(measured[delay:], true[:-delay]), (system, delay, name)


def test_the_sensed_systems_are_found_by_name_in_a_build(built):
    assert default_system(built, sensed=True) == built / SENSED_SYSTEM_FILE
    assert default_system(built, native=True, sensed=True) == built / NATIVE_SENSED_SYSTEM_FILE


def test_the_c_kernel_and_the_python_loop_give_the_same_noisy_sensed_run(built, monkeypatch):
    from tests.helpers import require_c_kernel, spy_on_loops

    require_c_kernel()
    used = spy_on_loops(monkeypatch)
    runs = []
    for flag in ("1", "0"):
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", flag)
        runs.append(api.simulate(built / NATIVE_SENSED_SYSTEM_FILE, stop_time=STOP, algorithm="jacobi",
                                 parameter_set="jacobi", parameters={**NOISE, "sensor.seed": 11}))
    assert used == ["python", "kernel"]
    assert same_bits(runs[0].to_numpy(), runs[1].to_numpy())
