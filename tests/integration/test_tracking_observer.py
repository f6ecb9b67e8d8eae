"""The streaming tracking observer on a real run: the same errors as the written table."""

import pytest

from orchestrator.tora.metrics import tracking_rms


def test_tracking_observer_sums_the_same_errors_as_the_table(system_file):
    from orchestrator.api import simulate
    from orchestrator.tora.metrics import TrackingObserver

    tracking = TrackingObserver()
    frame = simulate(system_file, stop_time=3.0, observers=[tracking])
    expected = tracking_rms(frame)
    for axis, value in tracking.rms().items():
        assert value == pytest.approx(expected[axis], rel=1e-12)
    assert tracking.steps == 3000 and tracking.last_time == pytest.approx(3.0)
