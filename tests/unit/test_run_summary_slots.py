"""The run summary of a system without the slot column prints no slot ends."""

import numpy as np

from orchestrator.tora.metrics import TrackingObserver


def test_a_system_without_the_slot_column_prints_no_slot_ends():
    tracking = TrackingObserver()
    names = ["time", "controller.qN1", "controller.qN2", "controller.qN3", "plant.q1", "plant.q2", "plant.q3"]
    tracking.started(names, None, 0.0, np.zeros(len(names)), 2)
    tracking.stepped(1, 0.001, np.array([0.001, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0]))
    assert tracking.rms() is not None and tracking.slot_end_errors() is None
