"""The native plant and controller against the Python ones, bit for bit, at
communication steps where the integrator takes several substeps and rejects some.

toraplant_native.c promises to agree with toraplant_physics.py "to the last bit on
the same libm".  At the default 1 ms step every step is one accepted substep, so its
error norm and step control never change a number; here the steps are 1 ms, 7 ms,
50 ms and 0.3 s, the tolerances loose and tight, and every comparison is ==.  The C
plant does not expose its substep counters, so the rejections are counted on the
Python integrator that reproduces its numbers exactly.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract

from orchestrator import api
from tests.native_slave import OUTPUTS, Slave
from tests.plant import DormandPrince45, PlantParameters, ToraDynamics

START = {"q1_0": 0.3, "dq1_0": 0.5, "q3_0": -0.1}
#: (step, steps, rtol, atol, whether substeps are rejected on the way)
CASES = [
    (0.001, 400, 1e-10, 1e-12, False),
    (0.001, 400, 1e-3, 1e-5, False),
    (0.007, 200, 1e-10, 1e-12, True),
    (0.007, 200, 1e-6, 1e-8, False),
    (0.05, 40, 1e-10, 1e-12, True),
    (0.05, 40, 1e-6, 1e-8, True),
    (0.3, 8, 1e-10, 1e-12, True),
    (0.3, 8, 1e-6, 1e-8, True),
    (0.3, 8, 1e-3, 1e-5, True),
]


def forces(t: float) -> tuple[float, float, float]:
    """Inputs that change every step, on all three axes."""
    return 3.0 * math.sin(1.3 * t), 0.5 * math.cos(0.7 * t), 2.0 * math.sin(0.4 * t + 1.0)


@pytest.fixture(scope="module")
def unzipped(built, tmp_path_factory):
    def unzip(name: str) -> tuple[Path, Path]:
        fmu = built / f"{name}.fmu"
        return fmu, Path(extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(name))))

    return {name: unzip(name) for name in ("ToraPlantNative", "ToraPlant")}


@pytest.fixture
def plants(unzipped):
    made = []

    def make(name: str) -> Slave:
        made.append(Slave(*unzipped[name], name=name))
        return made[-1]

    yield make
    for plant in made:
        plant.free()


@pytest.mark.parametrize("h, steps, rtol, atol, rejects", CASES, ids=[f"h={c[0]}-rtol={c[2]}" for c in CASES])
def test_the_native_plant_is_the_python_integrator_to_the_last_bit(plants, h, steps, rtol, atol, rejects):
    native = plants("ToraPlantNative")
    native.initialize(rtol=rtol, atol=atol, **START)
    parameters = PlantParameters(rtol=rtol, atol=atol, **START)
    dynamics = ToraDynamics.from_parameters(parameters)
    integrator = DormandPrince45(dynamics, rtol, atol)
    y = parameters.initial_state
    for k in range(steps):
        inputs = forces(k * h)
        native.set(Q1=inputs[0], Q2=inputs[1], Q3=inputs[2])
        native.step(k * h, h)
        y = integrator.advance_by(y, h, inputs, k * h)
        expected = [*y, *dynamics.accelerations(y[0], y[3], *inputs)]
        assert native.get(*OUTPUTS) == expected, f"step {k} at t = {k * h!r}"
    print(f"h = {h}, rtol = {rtol}: {integrator.substeps} substeps, {integrator.rejected} rejected in {steps} steps")
    assert native.errors() == []
    assert (integrator.rejected > 0) == rejects, integrator.rejected
    assert abs(y[0] - START["q1_0"]) > 0.1  # it moved


@pytest.mark.parametrize("h, steps", [(0.001, 300), (0.007, 100), (0.05, 30), (0.3, 8)])
def test_the_native_and_the_python_fmu_agree_to_the_last_bit(plants, h, steps):
    """Both FMUs through FMI, tolerances retuned half way (the step proposal carries over)."""
    pair = plants("ToraPlantNative"), plants("ToraPlant")
    for plant in pair:
        plant.initialize(**START)
    for k in range(steps):
        if k == steps // 2:
            for plant in pair:
                plant.set(rtol=1e-7, atol=1e-9)
        for plant in pair:
            inputs = forces(k * h)
            plant.set(Q1=inputs[0], Q2=inputs[1], Q3=inputs[2])
            plant.step(k * h, h)
        assert pair[0].get(*OUTPUTS) == pair[1].get(*OUTPUTS), f"step {k} at t = {k * h!r}"
    assert pair[0].errors() == pair[1].errors() == []


@pytest.mark.parametrize(
    "h, stop_time, tolerances",
    [(0.007, 4.2, {}), (0.05, 6.0, {}), (0.05, 6.0, {"plant.rtol": 1e-6, "plant.atol": 1e-8}), (0.3, 6.0, {})],
    ids=["7ms", "50ms", "50ms-loose", "300ms"],
)
def test_the_closed_loop_is_bit_identical_at_coarse_steps(built, h, stop_time, tolerances):
    """Every pairing of Python and native controller and plant, through the slot changes."""
    python, native = built / "ToraClosedLoop.ssp", built / "ToraClosedLoopNative.ssp"

    def run(system, **replace):
        return api.simulate(system, stop_time=stop_time, step_size=h, parameters=tolerances,
                            replace={name: built / fmu for name, fmu in replace.items()})

    runs = {
        "python": run(python),
        "native": run(native),
        "native plant": run(python, plant="ToraPlantNative.fmu"),
        "native controller": run(python, controller="SsgfptControllerNative.fmu"),
    }
    reference = runs.pop("python")
    assert len(reference) == round(stop_time / h) + 1
    assert set(reference["controller.active_axis"]) == {1, 2, 3}
    assert reference["plant.q1"].abs().max() > 0.05
    for name, run in runs.items():
        assert list(run.columns) == list(reference.columns)
        differs = [c for c in reference.columns if not np.array_equal(run[c].to_numpy(), reference[c].to_numpy())]
        assert differs == [], f"{name} at h = {h}: {differs}"
