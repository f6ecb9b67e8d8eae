"""Get/set FMU state: both FMUs and the master return to a saved point exactly."""

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator.api import open_execution, prepared_system
from tests.helpers import restore_serialized, serialized_states


class Rows:
    def __init__(self):
        self.rows = {}

    def started(self, columns, types, time, values, total_steps):
        self.columns = list(columns)

    def stepped(self, step, time, values):
        self.rows.setdefault(step, []).append(values.copy())

    def finished(self, error):
        pass


@pytest.mark.parametrize("model", ["ToraPlant", "SsgfptController"])
def test_fmus_declare_state_support(built, model):
    cs = read_model_description(str(built / f"{model}.fmu")).coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_save_at_10_s_run_to_12_restore_and_rerun_gives_identical_outputs(system_file, algorithm):
    rows = Rows()
    with prepared_system(system_file, stop_time=12.0) as p:
        with open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=12.0,
                            step_size=0.001, algorithm=algorithm, observers=[rows]) as execution:
            execution.initialize()
            execution.run_until(10_000)
            saved = execution.checkpoint()
            execution.run_until(12_000)
            execution.restore(saved)
            assert execution.time == pytest.approx(10.0)
            execution.run_until(12_000)
            execution.release(saved)
    for step in range(10_001, 12_001):
        first, second = rows.rows[step]
        assert np.array_equal(first, second), step
    # and the state really moved between 10 and 12 s
    assert not np.array_equal(rows.rows[10_001][0], rows.rows[12_000][0])


def test_serialized_state_round_trip(system_file):
    rows = Rows()
    with prepared_system(system_file, stop_time=2.0) as p:
        with open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=2.0,
                            step_size=0.001, observers=[rows]) as execution:
            execution.initialize()
            execution.run_until(1_000)
            blobs, saved_values = serialized_states(execution)
            execution.run_until(1_500)
            restore_serialized(execution, blobs, saved_values, 1_000)
            execution.run_until(1_500)
    for step in range(1_001, 1_501):
        first, second = rows.rows[step]
        assert np.array_equal(first, second), step
