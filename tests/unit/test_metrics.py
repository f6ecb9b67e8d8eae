"""Metric computations on synthetic results with known answers."""

import numpy as np
import pandas as pd
import pytest

from orchestrator.tora.metrics import axis_metrics, cycle_table, rms, slot_ends, tracking_rms


def synthetic_frame(n=12, axis_pattern=None, q1=None, qN1=None, adaptivity=None, ddq_des=None, ddq1=None):
    """Rows t_0..t_n; controller columns of row k+1 belong to cycle k."""
    time = np.arange(n + 1) * 0.1
    zeros = np.zeros(n + 1)
    frame = pd.DataFrame({"time": time})
    pattern = axis_pattern or [1] * n
    frame["controller.active_axis"] = [1] + list(pattern)
    frame["controller.adaptivity_on"] = [0] + list(adaptivity if adaptivity is not None else [1] * n)
    frame["controller.ddq_des"] = [0.0] + list(ddq_des if ddq_des is not None else [0.0] * n)
    frame["controller.Q1"] = zeros
    for i in (1, 2, 3):
        frame[f"controller.qN{i}"] = [0.0] + list(qN1 if (i == 1 and qN1 is not None) else [0.0] * n)
        frame[f"plant.q{i}"] = list(q1) + [0.0] if (i == 1 and q1 is not None) else zeros
        frame[f"plant.ddq{i}"] = [0.0] + list(ddq1) if (i == 1 and ddq1 is not None) else zeros
    return frame


def test_rms_of_known_values():
    assert rms(np.array([3.0, 4.0, 0.0, 0.0])) == pytest.approx(2.5)
    assert np.isnan(rms(np.array([])))


def test_cycle_table_pairs_controller_rows_with_the_previous_plant_row():
    q1 = np.arange(12) * 1.0  # q1(t_k) = k
    qN1 = np.arange(12) * 1.0 + 0.5  # the controller's nominal at t_k (written in row k+1)
    table = cycle_table(synthetic_frame(q1=q1, qN1=qN1))
    assert np.allclose(table.error(1), 0.5)
    assert tracking_rms(synthetic_frame(q1=q1, qN1=qN1))[1] == pytest.approx(0.5)


def test_slot_ends_are_last_cycles_of_each_run():
    own = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1], dtype=bool)
    assert slot_ends(own).tolist() == [1, 6, 8]


def test_axis_metrics_on_a_known_pattern():
    pattern = [1, 1, 1, 2, 2, 2, 1, 1, 1, 2, 2, 2]
    q1 = np.zeros(12)
    qN1 = np.array([0.1, 0.2, 0.3, 9, 9, 9, 0.4, 0.5, 0.6, 9, 9, 9])  # error = qN1 - 0
    adaptivity = [0, 1, 1, 0, 1, 1, 0, 1, 1, 0, 1, 1]
    ddq_des = [1.0] * 12
    ddq1 = [1.0, 1.5, 0.5, 0, 0, 0, 1.0, 3.0, 1.0, 0, 0, 0]  # realized (row k+1) vs desired of cycle k
    table = cycle_table(synthetic_frame(axis_pattern=pattern, q1=q1, qN1=qN1, adaptivity=adaptivity,
                                        ddq_des=ddq_des, ddq1=ddq1))
    m = axis_metrics(table, 1)
    own = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert m["rms_own_slots"] == pytest.approx(np.sqrt(np.mean(own**2)))
    assert m["rms_whole_run"] == pytest.approx(np.sqrt(np.mean(qN1**2)))
    assert m["max_slot_end_error"] == pytest.approx(0.6)  # slot ends: 0.3 and 0.6
    assert m["slots"] == 2
    # adaptive own cycles 1, 2, 7, 8: mismatches 0.5, -0.5, 2.0, 0.0
    assert m["acceleration_rms"] == pytest.approx(np.sqrt((0.25 + 0.25 + 4.0 + 0.0) / 4))
    assert m["acceleration_median_abs"] == pytest.approx(0.5)


def test_axis_metrics_can_use_another_runs_adaptive_cycles():
    pattern = [1] * 12
    table = cycle_table(synthetic_frame(axis_pattern=pattern, adaptivity=[0] * 12, ddq_des=[2.0] * 12,
                                        ddq1=[1.0] * 12))
    assert np.isnan(axis_metrics(table, 1)["acceleration_rms"])
    steps = np.array([0, 0, 1, 1] + [0] * 8, dtype=bool)
    assert axis_metrics(table, 1, adaptive_steps=steps)["acceleration_rms"] == pytest.approx(1.0)
