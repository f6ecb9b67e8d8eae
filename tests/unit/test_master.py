"""The master with fake slaves: ordering, Jacobi vs Gauss-Seidel, initial values, time."""

import pytest

from orchestrator.master import Connection, Execution, MasterError, StepFailed, steps_between
from tests.fakes import FakeSlave, ListObserver


def counter_and_follower(log=None):
    """A counts its steps; B copies its input u to y when it steps."""
    a = FakeSlave("a", {"x": 0.0}, law=lambda t, h, u, v: {"x": v["x"] + 1.0}, log=log)
    b = FakeSlave("b", {"y": 0.0}, ["u"], law=lambda t, h, u, v: {"y": u["u"]}, log=log)
    return a, b, [Connection("a", "x", "b", "u")]


def run(slaves, connections, algorithm, stop=0.5, step=0.1, observers=()):
    execution = Execution(slaves, connections, step, algorithm=algorithm, observers=observers)
    execution.setup(stop)
    execution.initialize()
    execution.run()
    return execution


def test_gauss_seidel_steps_in_order_with_the_newest_values():
    log = []
    a, b, connections = counter_and_follower(log)
    run([a, b], connections, "gauss-seidel")
    assert [u["u"] for u in b.inputs_seen] == [1.0, 2.0, 3.0, 4.0, 5.0]
    steps = [entry for entry in log if entry[1] == "step"]
    assert [entry[0] for entry in steps] == ["a", "b"] * 5


def test_gauss_seidel_order_is_the_given_order():
    a, b, connections = counter_and_follower()
    run([b, a], connections, "gauss-seidel")
    assert [u["u"] for u in b.inputs_seen] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_jacobi_uses_the_values_of_the_previous_communication_point():
    a, b, connections = counter_and_follower()
    run([a, b], connections, "jacobi")
    assert [u["u"] for u in b.inputs_seen] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_initial_outputs_propagate_through_a_chain_before_the_first_step():
    """c <- b <- a, with b's output a direct function of its input (needs two sweeps)."""
    a = FakeSlave("a", {"x": 7.0})
    b = FakeSlave("b", {"y": 0.0}, ["u"], feedthrough=lambda u: {"y": 2 * u["u"]})
    c = FakeSlave("c", {"z": 0.0}, ["v"])
    connections = [Connection("b", "y", "c", "v"), Connection("a", "x", "b", "u")]
    run([c, b, a], connections, "jacobi", stop=0.1)
    assert c.inputs_seen[0]["v"] == 14.0


def test_algebraic_loop_that_never_settles_is_reported():
    a = FakeSlave("a", {"x": 0.0}, ["u"], feedthrough=lambda u: {"x": u["u"] + 1})
    b = FakeSlave("b", {"y": 0.0}, ["v"], feedthrough=lambda u: {"y": u["v"] + 1})
    execution = Execution([a, b], [Connection("a", "x", "b", "v"), Connection("b", "y", "a", "u")], 0.1)
    execution.setup(1.0)
    with pytest.raises(MasterError, match="algebraic loop"):
        execution.initialize()


def test_time_is_counted_in_whole_steps():
    a = FakeSlave("a", {"x": 0.0})
    observer = ListObserver()
    execution = run([a], [], "gauss-seidel", stop=1.0, step=0.1, observers=[observer])
    assert execution.total_steps == 10
    assert a.step_times == [k * 0.1 for k in range(10)]
    assert [t for t, _ in observer.rows] == [k * 0.1 for k in range(11)]
    assert observer.error is None


def test_thirty_seconds_at_one_millisecond_is_thirty_thousand_steps():
    assert steps_between(0.0, 30.0, 0.001) == 30000
    assert steps_between(0.0, 0.3, 0.1) == 3


def test_fractional_stop_time_is_refused():
    with pytest.raises(MasterError, match="whole number"):
        steps_between(0.0, 1.0005, 0.001)


def test_observers_see_every_output_column():
    a, b, connections = counter_and_follower()
    observer = ListObserver()
    run([a, b], connections, "gauss-seidel", observers=[observer])
    assert observer.columns == ["a.x", "b.y"]
    assert observer.rows[-1] == (pytest.approx(0.5), [5.0, 5.0])


def test_start_values_reach_their_slave():
    a, b, connections = counter_and_follower()
    execution = Execution([a, b], connections, 0.1)
    execution.setup(0.2, {"b": {"gain": 3}})
    assert b.start_values == {"gain": 3}
    with pytest.raises(MasterError, match="unknown instance"):
        execution.setup(0.2, {"nope": {"x": 1}})


@pytest.mark.parametrize(
    "connection, message",
    [
        (Connection("a", "nothing", "b", "u"), "has no output 'nothing'"),
        (Connection("zz", "x", "b", "u"), "no instance 'zz'"),
        (Connection("b", "y", "a", "x"), "is not an input"),
    ],
)
def test_bad_connections_are_named(connection, message):
    a = FakeSlave("a", {"x": 0.0})
    b = FakeSlave("b", {"y": 0.0}, ["u"])
    with pytest.raises(MasterError, match=message):
        Execution([a, b], [connection], 0.1)


def test_type_mismatch_in_a_connection_is_refused():
    a = FakeSlave("a", {"flag": 0.0}, types={"flag": "Boolean"})
    b = FakeSlave("b", {"y": 0.0}, ["u"])
    with pytest.raises(MasterError, match="type mismatch, Boolean -> Real"):
        Execution([a, b], [Connection("a", "flag", "b", "u")], 0.1)


def test_an_input_with_two_sources_is_refused():
    a = FakeSlave("a", {"x": 0.0, "w": 0.0})
    b = FakeSlave("b", {"y": 0.0}, ["u"])
    with pytest.raises(MasterError, match="two sources"):
        Execution([a, b], [Connection("a", "x", "b", "u"), Connection("a", "w", "b", "u")], 0.1)


def test_failure_mid_run_reaches_the_observers():
    a = FakeSlave("a", {"x": 0.0}, fail_at=0.3)
    observer = ListObserver()
    with pytest.raises(StepFailed, match="a returned fmi2Error at t = 0.3"):
        run([a], [], "gauss-seidel", stop=1.0, observers=[observer])
    assert isinstance(observer.error, StepFailed)
    assert len(observer.rows) == 4  # t = 0, 0.1, 0.2, 0.3 (the last finished step ended at 0.3)


def test_unknown_algorithm_and_bad_step():
    with pytest.raises(MasterError, match="unknown algorithm"):
        Execution([], [], 0.1, algorithm="magic")
    with pytest.raises(MasterError, match="step size"):
        Execution([], [], 0.0)


def _rss_mb():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024


def test_memory_stays_flat_in_run_length_when_streaming(tmp_path):
    """300,000 steps streamed to CSV: the memory after 300k steps is that after 50k."""
    from orchestrator.observers import CsvWriter

    class Probe(ListObserver):
        def stepped(self, step, time, values):
            if step in (50_000, 300_000):
                self.rows.append((step, _rss_mb()))

    class Quiet(FakeSlave):
        """Keeps no history (the plain fake records every step for its tests)."""

        def do_step(self, time, step_size):
            self.values["x"] = time + step_size

    a = Quiet("a", {"x": 0.0, "y": 1.0, "z": 2.0})
    probe = Probe()
    execution = Execution([a], [], 0.001, observers=[CsvWriter(tmp_path / "long.csv"), probe])
    execution.setup(300.0)
    execution.initialize()
    execution.run()
    (_, at_50k), (_, at_300k) = [row for row in probe.rows if isinstance(row[0], int)]
    assert at_300k - at_50k < 5.0
    assert sum(1 for _ in open(tmp_path / "long.csv")) == 300_002
