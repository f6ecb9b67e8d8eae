"""The master's direct-feedthrough rule (orchestrator/feedthrough.py, docs/design.md
"Coupling"): under Jacobi a slave whose model description declares an output to
depend on an input gets its inputs again after the outputs are read, and its
outputs are read again, without a step; FMUs that declare nothing are left alone.
The Python loop and the C kernel agree to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.feedthrough import declares_feedthrough
from orchestrator.fmu_slave import read_fmu_description
from orchestrator.master import Connection, Execution
from orchestrator.session import open_execution
from tests.fakes import FakeSlave
from tests.fmi3_fmus import build_probes
from tests.helpers import require_c_kernel, spy_on_loops


def sensed_chain(declared: bool, algorithm: str = "jacobi"):
    """source (x = step count) -> gain (y = 2 u, computed when read) -> sink."""
    source = FakeSlave("source", {"x": 0.0}, law=lambda t, h, u, v: {"x": v["x"] + 1.0})
    gain = FakeSlave("gain", {"y": 0.0}, ["u"], feedthrough=lambda u: {"y": 2.0 * u["u"]})
    gain.direct_feedthrough = declared
    sink = FakeSlave("sink", {"z": 0.0}, ["w"])
    execution = Execution([source, gain, sink], [Connection("source", "x", "gain", "u"),
                                                 Connection("gain", "y", "sink", "w")], 1.0, algorithm=algorithm)
    execution.setup(5.0)
    execution.initialize()
    execution.run()
    return [seen["w"] for seen in sink.inputs_seen]


def test_under_jacobi_a_declared_feedthrough_block_adds_no_step_of_delay():
    # source.x after k steps is k; the sink steps from t_k with what it was given at t_k
    assert sensed_chain(True) == [0.0, 2.0, 4.0, 6.0, 8.0]  # 2 x(t_k): as if wired to the source
    assert sensed_chain(False) == [0.0, 0.0, 2.0, 4.0, 6.0]  # undeclared: one step more
    assert sensed_chain(True, "gauss-seidel") == sensed_chain(False, "gauss-seidel") == [2.0, 4.0, 6.0, 8.0, 10.0]


def test_only_an_explicit_dependency_on_an_input_counts(probes):
    assert declares_feedthrough(read_fmu_description(probes["Probe3"]))
    assert declares_feedthrough(read_fmu_description(probes["Probe2"]))
    assert not declares_feedthrough(read_fmu_description(probes["Probe2Undeclared"]))


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    return build_probes(tmp_path_factory.mktemp("probes"))


#: a.y -> b.u and b.x (an integrator) -> a.u: y = k u + bias is computed when u is set.
CONNECTIONS = [Connection("a", "y", "b", "u"), Connection("b", "x", "a", "u")]


def end_values(probes, first: str, second: str):
    components = [("a", probes[first]), ("b", probes[second])]
    start = {"a": {"k": -0.75, "bias": 1.0, "u": 1.0}, "b": {"k": 1.5, "u": 0.0}}
    with open_execution(components, CONNECTIONS, start, start_time=0.0, stop_time=1.0, step_size=0.01,
                        algorithm="jacobi") as execution:
        execution.initialize()
        execution.run()
        column = {name: i for i, name in enumerate(execution.columns)}
        return {name: execution.values[column[name]] for name in ("a.y", "b.y", "b.x")}, execution.feedthrough


@pytest.mark.parametrize("pure_python", ["1", "0"])
def test_probes_that_declare_feedthrough_end_consistent_in_both_loops(probes, monkeypatch, pure_python):
    require_c_kernel()
    used = spy_on_loops(monkeypatch)
    monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", pure_python)
    for pair in (("Probe2", "Probe2"), ("Probe3", "Probe2"), ("Probe2", "Probe3")):
        values, feedthrough = end_values(probes, *pair)
        assert feedthrough == [0, 1]
        # the outputs belong to the inputs of the same communication point
        assert values["b.y"] == 1.5 * values["a.y"] and values["a.y"] == -0.75 * values["b.x"] + 1.0
    values, feedthrough = end_values(probes, "Probe2Undeclared", "Probe2Undeclared")
    assert feedthrough == [] and values["b.y"] != 1.5 * values["a.y"]  # left alone: b.y is a step behind
    assert set(used) == {"python" if pure_python == "1" else "kernel"}


def test_kernel_and_python_loop_agree_to_the_bit_with_feedthrough(probes, monkeypatch):
    require_c_kernel()
    results = []
    for flag in ("1", "0"):
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", flag)
        values, _ = end_values(probes, "Probe3", "Probe2")
        results.append(np.array(list(values.values())))
    assert np.array_equal(results[0].view(np.int64), results[1].view(np.int64))
