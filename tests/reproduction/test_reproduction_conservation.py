"""The plant's conservation laws (docs/design.md, section 1) hold in a closed-loop run
to solver precision: they are what makes the `independent` scenario's claim untestable."""

import numpy as np
import pytest

from orchestrator.api import simulate
from orchestrator.tora.scenarios import SCENARIOS

#: Table 1's exact plant, as the plant FMU's defaults.
M, L, m, THETA = 5.0, 1.0, 2.0, 6.0


@pytest.mark.parametrize("scenario", list(SCENARIOS))
@pytest.mark.parametrize("adaptive", [True, False])
def test_momenta_stay_zero_from_rest_whatever_the_torque(system_file, scenario, adaptive):
    parameters = {**SCENARIOS[scenario].overrides, "controller.adaptive": adaptive}
    frame = simulate(system_file, stop_time=6.0, parameters=parameters)
    q1, q2, q3, dq1, dq2, dq3 = (frame[f"plant.{name}"].to_numpy() for name in ("q1", "q2", "q3", "dq1", "dq2", "dq3"))
    torque = frame["controller.Q1"].to_numpy()
    assert np.max(np.abs(torque)) > 1.0  # the torque really drives the plant
    scale = np.max(np.abs(dq1))
    assert scale > 0.1
    # Dial: Theta (q1' + q2') = 0 and q1 + q2 = 0; the plant computes q2'' as -q1''.
    assert np.max(np.abs(THETA * (dq1 + dq2))) <= 1e-12
    assert np.max(np.abs(q1 + q2)) <= 1e-12
    # Cart: (m+M) q3' + mL cos q1 q1' = 0 and q3 = -mL sin q1/(m+M), to rounding.
    assert np.max(np.abs((m + M) * dq3 + m * L * np.cos(q1) * dq1)) <= 1e-12 * (m + M) * max(1.0, scale)
    assert np.max(np.abs(q3 + m * L * np.sin(q1) / (m + M))) <= 1e-12


def test_a_moving_start_keeps_its_momenta_instead(system_file):
    """Not an artefact of starting at rest: nonzero initial momenta stay what they were."""
    start = {"plant.dq1_0": 0.3, "plant.dq2_0": -0.1, "plant.dq3_0": 0.05}
    frame = simulate(system_file, stop_time=3.0, parameters=start)
    q1, dq1, dq2, dq3 = (frame[f"plant.{name}"].to_numpy() for name in ("q1", "dq1", "dq2", "dq3"))
    dial = THETA * (dq1 + dq2)
    cart = (m + M) * dq3 + m * L * np.cos(q1) * dq1
    assert dial[0] == pytest.approx(THETA * 0.2) and cart[0] == pytest.approx((m + M) * 0.05 + m * L * 0.3)
    assert np.max(np.abs(dial - dial[0])) <= 1e-12
    assert np.max(np.abs(cart - cart[0])) <= 1e-11
