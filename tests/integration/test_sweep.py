"""tora-cosim sweep: real FMUs, real Dask clusters on loopback, every run a full co-simulation.

Every test is bounded by an alarm; clusters and processes started here are stopped here.
Runs are short (1-5 s of simulated time) to keep the file well under a minute.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.api import simulate
from orchestrator.tora.cli import main
from orchestrator.tora.metrics import axis_metrics, cycle_table
from orchestrator.tora.sweep import (
    AXIS_METRICS,
    SystemInfo,
    metric_columns,
    plan_runs,
    run_key,
    sweep,
)
from tests.helpers import loopback_dask_client

DASK = Path(sys.executable).with_name("dask")
if not DASK.exists():  # pragma: no cover - dask installed outside this interpreter's folder
    DASK = Path(shutil.which("dask") or DASK)
TEST_SECONDS = 120


@pytest.fixture(autouse=True)
def deadline():
    """No test may hang: SIGALRM raises in the main thread after TEST_SECONDS."""
    def expired(signum, frame):
        raise TimeoutError(f"test took longer than {TEST_SECONDS} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(TEST_SECONDS)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="module")
def client():
    """One LocalCluster of 2 single-threaded worker processes for the API tests."""
    with loopback_dask_client() as dask_client:
        yield dask_client


def single_run_metrics(system_file, parameters, stop_time):
    """What one 'tora-cosim run' gives for these parameters, in this process."""
    frame = simulate(system_file, stop_time=stop_time, parameters=parameters)
    table = cycle_table(frame)
    row = {}
    for axis in (1, 2, 3):
        for name, value in axis_metrics(table, axis, adaptive_steps=None).items():
            row[f"q{axis}_{name}"] = value
    return row


def same(a, b) -> bool:
    a, b = float(a), float(b)
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_plan_types_keys_samples_and_factors(system_file):
    info = SystemInfo.read(system_file)
    plan = plan_runs(info, grid={"controller.Ac1": "-2:-1:3", "controller.adaptive": "true,false"},
                     fixed={"plant.m": "2"}, stop_time=2)
    assert len(plan.runs) == 6
    assert [r.parameters["controller.adaptive"] for r in plan.runs[:2]] == [True, False]  # the last axis is fastest
    assert all(r.parameters["plant.m"] == 2.0 for r in plan.runs)
    assert plan.heatmap_axes() == (0, 1)
    # The key is stable: value spelling, assignment order and repetition do not change it.
    again = plan_runs(info, grid=[("controller.adaptive", ["TRUE", "0"]), ("controller.Ac1", [-2.0, -1.5, -1])],
                      fixed={"plant.m": 2.0}, stop_time=2.0)
    assert {r.key for r in again.runs} == {r.key for r in plan.runs}
    assert run_key({"a.b": 1.0, "c.d": True}, "default", 2, 0.001, "jacobi") == \
        run_key({"c.d": True, "a.b": 1.0}, "default", 2.0, 0.001, "jacobi")
    assert run_key({"a.b": 1.0}, "default", 2, 0.001, "jacobi") != run_key({"a.b": 1.0}, "default", 3, 0.001, "jacobi")
    # Random points: reproducible from the seed, inside the bounds; factors scale the FMU's default.
    draw = dict(uniform={"controller.Lambda": (3.0, 5.0)}, factor={"controller.M_a": (0.5, 2.0)}, samples=4, seed=7,
                modes="adaptive,non_adaptive", stop_time=2)
    first, second = plan_runs(info, **draw), plan_runs(info, **draw)
    assert [r.key for r in first.runs] == [r.key for r in second.runs] and len(first.runs) == 8
    assert {r.key for r in plan_runs(info, **{**draw, "seed": 8}).runs}.isdisjoint({r.key for r in first.runs})
    for run in first.runs:
        assert 3.0 <= run.head["controller.Lambda"] <= 5.0
        factor = run.head["factor:controller.M_a"]
        assert 0.5 <= factor <= 2.0 and run.parameters["controller.M_a"] == 7.5 * factor  # M_a's start value
        assert run.parameters["controller.adaptive"] is (run.mode == "adaptive")
    assert first.heatmap_axes() is None


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--grid", "plant.nope=1,2"], "plant.nope: no such variable"),
        (["--grid", "nobody.m=1,2"], "no instance 'nobody'"),
        (["--grid", "controller.Lambda=1:2"], "START:STOP:COUNT"),
        (["--grid", "controller.adaptive=maybe,true"], "not a Boolean"),
        (["--grid", "controller.response_delay=0:1:3"], "not an Integer"),
        (["--uniform", "controller.Lambda=3:5"], "need --samples"),
        (["--samples", "3"], "at least one --uniform or --factor"),
        (["--factor", "controller.adaptive=0.5:2", "--samples", "2"], "only Real"),
        (["--grid", "controller.Lambda=3,4", "--set", "controller.Lambda=5"], "already given"),
        (["--modes", "adaptive", "--set", "controller.adaptive=false"], "--modes sets controller.adaptive"),
        (["--modes", "sometimes"], "unknown mode"),
        (["--metric", "nonsense"], "--metric"),
        (["--stop-time", "0.0005"], "whole number"),
    ],
)
def test_bad_sweeps_are_one_line_and_exit_2(system_file, tmp_path, capsys, arguments, message):
    code = main(["sweep", "--system", str(system_file), "--stop-time", "1", "--out", str(tmp_path / "s"),
                 "--no-progress", *arguments])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "s" / "runs.jsonl").exists()


# -- running ---------------------------------------------------------------------------------------------
def test_cli_grid_on_two_local_workers_equals_single_runs(system_file, tmp_path, capsys):
    out = tmp_path / "grid"
    code = main(["sweep", "--system", str(system_file), "--grid", "controller.Ac1=-2:-0.5:2",
                 "--grid", "controller.Lambda=3,5", "--stop-time", "5", "--workers", "2", "--out", str(out),
                 "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "4 runs (4 new on 2 worker(s), 0 reused from an earlier sweep), 0 failed" in printed
    table = pd.read_parquet(out / "sweep.parquet")
    csv = pd.read_csv(out / "sweep.csv")
    assert len(table) == len(csv) == 4
    assert list(table["status"]) == ["ok"] * 4
    assert [(r["controller.Ac1"], r["controller.Lambda"]) for _, r in table.iterrows()] == \
        [(-2.0, 3.0), (-2.0, 5.0), (-0.5, 3.0), (-0.5, 5.0)]
    for column in metric_columns():
        assert column in table.columns
        assert np.allclose(table[column], csv[column], rtol=1e-15, atol=0, equal_nan=True), column
    for _, row in table.iterrows():
        expected = single_run_metrics(system_file, {"controller.Ac1": row["controller.Ac1"],
                                                    "controller.Lambda": row["controller.Lambda"]}, 5.0)
        for name, value in expected.items():
            assert same(row[name], value), (name, row[name], value)
        for name in AXIS_METRICS[:5]:
            assert same(row[f"mean_{name}"], np.mean([expected[f"q{axis}_{name}"] for axis in (1, 2, 3)]))
        assert row["q1_slots"] == row["q2_slots"] == row["q3_slots"] == 1  # 5 s: one slot of each axis
        assert row["wall_time"] > row["sim_wall_time"] > 0
    heatmap = out / "heatmap_mean_max_slot_end_error.png"
    assert heatmap.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and heatmap.stat().st_size > 5000


SWEEP_PROCESS = """
import gc, sys
from orchestrator import startup_gc
from orchestrator.tora.cli import main
from orchestrator.tora.sweep.cluster import Cluster
from orchestrator.tora.sweep.worker import run_point
system, out = sys.argv[1:]
for name in ("first", "second"):
    code = main(["sweep", "--system", system, "--grid", "controller.Ac1=-2:-1:2", "--stop-time", "0.2",
                 "--workers", "2", "--out", out + "/" + name, "--no-progress", "--timeout", "60"])
    assert code == 0, (name, code)
assert "pandas" not in sys.modules, "the sweep imported pandas in the client"
assert gc.isenabled(), "the sweep left garbage collection off"
startup_gc.defer()  # as the command line does before a cluster starts
cluster = Cluster(workers=1)
try:
    assert gc.isenabled(), "collection is still off after the cluster started"
    task = dict(stop_time=0.05, step_size=0.001, parameters={}, algorithm="gauss-seidel")
    assert cluster.client.submit(run_point, task, system).result()["status"] == "ok"
    state = cluster.client.run(lambda: ("pandas" in sys.modules, gc.isenabled()))
    assert list(state.values()) == [(False, True)], state
finally:
    cluster.close()
print("ok")
"""


def test_the_sweep_process_needs_no_pandas_and_collects_garbage_again(system_file, tmp_path):
    """What keeps the sweep command's start-up short (benchmarks/sweep.md): neither the
    client nor a worker imports pandas; garbage collection, off while the command
    imports, is on again in the client and in its forked workers; a second local
    cluster in the same process forks and finishes like the first."""
    completed = subprocess.run([sys.executable, "-c", SWEEP_PROCESS, str(system_file), str(tmp_path)],
                               capture_output=True, text=True, timeout=TEST_SECONDS - 10)
    assert completed.returncode == 0 and completed.stdout.strip().endswith("ok"), completed.stderr[-3000:]
    for name in ("first", "second"):
        assert len(pd.read_csv(tmp_path / name / "sweep.csv")) == 2


def test_random_sample_in_both_modes(system_file, tmp_path, client):
    result = sweep(system_file, uniform={"controller.Lambda": (3.0, 5.0)}, factor={"plant.m": (0.9, 1.1)},
                   samples=2, seed=3, modes=["adaptive", "non_adaptive"], stop_time=1.0, out=tmp_path / "mc",
                   client=client)
    frame = result.frame
    assert result.executed == 4 and result.failed == 0 and list(frame["mode"]) == ["adaptive", "non_adaptive"] * 2
    assert list(frame["sample"]) == [0, 0, 1, 1]
    for sample in (0, 1):
        pair = frame[frame["sample"] == sample]
        assert pair["controller.Lambda"].nunique() == 1 and pair["plant.m"].nunique() == 1
    assert np.allclose(frame["plant.m"], 2.0 * frame["factor:plant.m"], rtol=0, atol=0)
    assert (frame.loc[frame["mode"] == "non_adaptive", "q1_adaptive_cycles"] == 0).all()
    assert (frame.loc[frame["mode"] == "adaptive", "q1_adaptive_cycles"] > 0).all()
    assert "heatmap" not in result.files  # no 2-D grid
    row = frame.iloc[1]
    expected = single_run_metrics(system_file, {"controller.Lambda": row["controller.Lambda"],
                                                "plant.m": row["plant.m"], "controller.adaptive": False}, 1.0)
    assert all(same(row[name], value) for name, value in expected.items())


def test_a_refused_value_is_a_failed_row_and_the_others_succeed(system_file, tmp_path, client):
    result = sweep(system_file, grid={"controller.Lambda": [-1.0, 4.0], "controller.Ac1": [-2.0, -0.75]},
                   stop_time=1.0, out=tmp_path / "fail", client=client)
    frame = result.frame
    assert len(frame) == 4 and result.failed == 2 and not result.ok
    failed = frame[frame["controller.Lambda"] == -1.0]
    good = frame[frame["controller.Lambda"] == 4.0]
    assert list(good["status"]) == ["ok", "ok"]
    for status in failed["status"]:
        assert status.startswith("failed: ") and "controller" in status and "fmi2Fatal" in status
        assert "\n" not in status
    assert failed[metric_columns()].isna().all().all()
    assert good["q1_rms_whole_run"].notna().all()
    # A heatmap with failed cells is still drawn.
    assert (tmp_path / "fail" / "heatmap_mean_max_slot_end_error.png").exists()


def test_resume_redoes_only_missing_and_failed_runs(system_file, tmp_path, client):
    from distributed import get_task_stream

    out = tmp_path / "resume"

    def run(values):
        with get_task_stream(client) as stream:
            result = sweep(system_file, grid={"controller.Lambda": values}, stop_time=1.0, out=out, client=client)
        done = {record["key"] for record in stream.data if str(record["key"]).startswith("tora-sweep-")}
        return result, len(done)

    first, tasks = run([-1.0, 3.0, 4.0])
    assert (first.executed, first.reused, first.failed, tasks) == (3, 0, 1, 3)
    journal_lines = len((out / "runs.jsonl").read_text().splitlines())
    assert journal_lines == 3

    second, tasks = run([-1.0, 3.0, 4.0, 5.0])  # the failed one again, and one new point
    assert (second.executed, second.reused, tasks) == (2, 2, 2)
    assert len(second.frame) == 4 and list(second.frame["controller.Lambda"]) == [-1.0, 3.0, 4.0, 5.0]
    before = first.frame.set_index("key")
    after = second.frame.set_index("key")
    for key in before.index[before["status"] == "ok"]:  # reused rows are the very same rows
        assert after.loc[key, "worker"] == before.loc[key, "worker"]
        for column in ("wall_time", "q2_rms_whole_run"):
            assert same(after.loc[key, column], before.loc[key, column])

    third, tasks = run([3.0, 4.0])  # a subset: nothing to do, no cluster needed
    assert (third.executed, third.reused, tasks) == (0, 2, 0)
    # The journal keeps every run ever finished here, one row per key.
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == len({row["key"] for row in rows}) == 4
    assert len(pd.read_parquet(out / "sweep.parquet")) == 2


# -- an existing cluster: dask scheduler + dask worker as separate processes ------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_port(port: int, process: subprocess.Popen, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if process.poll() is not None:
            raise RuntimeError(f"the scheduler exited with {process.returncode}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {seconds} s")


def _stop(process: subprocess.Popen) -> None:
    """SIGTERM to the process group this test started (the worker's nanny has a child)."""
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)


@pytest.mark.skipif(not DASK.exists(), reason="no dask command line")
def test_sweep_on_a_separately_started_scheduler_and_worker(system_file, tmp_path, capsys):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    space = tmp_path / "worker-space"
    space.mkdir()
    common = dict(cwd=space, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    scheduler = subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard", "--idle-timeout", "120"], **common)
    worker = None
    try:
        _wait_for_port(port, scheduler, 30)
        worker = subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                   "--no-dashboard", "--local-directory", str(space), "--death-timeout", "30"],
                                  **common)
        out = tmp_path / "remote"
        code = main(["sweep", "--system", str(system_file), "--scheduler", address, "--grid",
                     "controller.Lambda=3,4", "--stop-time", "1", "--out", str(out), "--no-progress"])
        printed = capsys.readouterr().out
        assert code == 0, printed
        table = pd.read_parquet(out / "sweep.parquet")
        assert list(table["status"]) == ["ok", "ok"]
        assert table["worker"].str.startswith("tcp://127.0.0.1:").all()
        assert table["worker"].nunique() == 1
        # The system file reached the worker as bytes, into its own local directory.
        assert list(space.rglob("tora-sweep-*.ssp"))
        expected = single_run_metrics(system_file, {"controller.Lambda": 4.0}, 1.0)
        assert all(same(table.iloc[1][name], value) for name, value in expected.items())
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)
    assert scheduler.poll() is not None and (worker is None or worker.poll() is not None)
