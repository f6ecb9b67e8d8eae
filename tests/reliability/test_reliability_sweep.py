"""Sweeps that end and stay consistent: a per-run timeout, one sweep per output folder,
a damaged journal ignored line by line, SIGTERM as a clean stop with nothing left in
the temporary folder."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.csvfile import LockedFile
from orchestrator.protocol import MasterError
from orchestrator.ssp import ComponentSpec, SystemSpec, fmu_connectors, write_ssp
from orchestrator.tora.sweep import sweep
from orchestrator.tora.sweep.journal import read_journal
from orchestrator.tora.sweep.spec import JOURNAL, LOCK_FILE
from orchestrator.tora.system import closed_loop_connections
from tests.helpers import pythonfmu_build
from tests.paths import DATA


@pytest.fixture(scope="module")
def hanging_system(built, tmp_path_factory) -> Path:
    """The closed loop plus an unconnected FMU that hangs in do_step when hang = 1."""
    from fmpy import read_model_description

    out = tmp_path_factory.mktemp("hanging")
    hanging = pythonfmu_build(DATA / "hanging_slave.py", out / "fmu")
    connections = closed_loop_connections()
    components = []
    for instance, model in (("controller", "SsgfptController"), ("plant", "ToraPlant")):
        fmu = built / f"{model}.fmu"
        inputs = [c.target_variable for c in connections if c.target_instance == instance]
        connectors = fmu_connectors(read_model_description(fmu, validate=False).modelVariables, inputs)
        components.append(ComponentSpec(instance, fmu, connectors=connectors))
    components.append(ComponentSpec("hung", hanging))
    return write_ssp(out / "Hanging.ssp", SystemSpec("Hanging", components, connections, step_size=0.001))


def test_a_hanging_run_becomes_a_timeout_row_and_the_sweep_ends(hanging_system, tmp_path):
    began = time.monotonic()
    result = sweep(hanging_system, out=tmp_path / "sweep", grid=[("hung.hang", ["0", "1"])], stop_time=0.2,
                   workers=2, timeout=3.0)
    statuses = dict(zip(result.frame["hung.hang"], result.frame["status"]))
    assert statuses[0] == "ok"
    assert statuses[1].startswith("failed: timeout (still running after 3 s)")
    assert result.failed == 1 and time.monotonic() - began < 60


def test_a_second_sweep_into_a_locked_folder_is_refused(system_file, tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    holder = LockedFile(out / LOCK_FILE, truncate=False, what="sweep folder")
    try:
        with pytest.raises(MasterError, match="another run is writing this sweep folder"):
            sweep(system_file, out=out, grid=[("plant.m", ["2"])], stop_time=0.1, workers=1)
    finally:
        holder.close()
    assert not (out / JOURNAL).exists()


@pytest.mark.parametrize("timeout", [0.0, -1.0, float("nan"), float("inf")])
def test_a_meaningless_timeout_is_refused(system_file, tmp_path, timeout):
    with pytest.raises(MasterError, match="--timeout"):
        sweep(system_file, out=tmp_path / "t", grid=[("plant.m", ["2"])], stop_time=0.1, timeout=timeout)


def test_a_damaged_journal_is_read_line_by_line(tmp_path, caplog):
    good = {"key": "a" * 16, "status": "ok", "mean_max_slot_end_error": 0.5}
    lines = [
        json.dumps(good).encode() + b"\n",
        b'{"key": "bad utf-8 \xff\xfe", "status": "ok"}\n',
        json.dumps({"key": ["a", "list"], "status": "ok"}).encode() + b"\n",
        json.dumps({"key": "b" * 16, "status": "ok", "mean_max_slot_end_error": "not a number"}).encode() + b"\n",
        json.dumps([1, 2, 3]).encode() + b"\n",
        json.dumps({"key": "c" * 16, "status": "ok"}).encode(),  # torn: no newline
    ]
    (tmp_path / JOURNAL).write_bytes(b"".join(lines))
    with caplog.at_level(logging.WARNING, logger="tora_cosim.sweep"):
        rows = read_journal(tmp_path)
    assert rows == {good["key"]: good}
    assert "5 damaged or incomplete line(s) ignored (first: line 2)" in caplog.text


def _files(folder: Path, pattern: str) -> list[Path]:
    """What matches under ``folder`` now (folders may vanish while it looks)."""
    found = []
    for root, names, files in os.walk(folder):
        found += [Path(root) / name for name in names + files if Path(name).match(pattern)]
    return found


def test_sigterm_stops_a_cli_sweep_with_130_and_leaves_no_temporary_files(system_file, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    process = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.tora.cli", "sweep", "--system", str(system_file), "--grid",
         "plant.m=1.5:2.5:6", "--stop-time", "20", "--workers", "2", "--out", str(tmp_path / "sweep"),
         "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ | {"TMPDIR": str(scratch)},
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not _files(scratch, "orchestrator-fmu-*"):
        time.sleep(0.1)  # the workers have extracted the FMUs: runs are going
    assert _files(scratch, "orchestrator-fmu-*"), "the sweep never started its runs"
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=90)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert _files(scratch, "*") == []


# -- memory bounded by the runs in flight, --workers and --scheduler checked, quick stops -------------------
HUGE_GRID = "controller.Ac1=-2:-0.25:10000000"
#: Runs the peak memory of the CLI in this process (VmHWM: its own peak, not the parent's).
PEAK_PROBE = ("import sys\nfrom orchestrator.tora.cli import main\ncode = main(sys.argv[1:])\n"
              "peak = next(int(line.split()[1]) for line in open('/proc/self/status') if line.startswith('VmHWM:'))\n"
              "print(peak // 1024)\nsys.exit(code)")


@pytest.fixture(scope="module")
def native_system(built) -> Path:
    """The all-native closed loop: the quickest runs there are."""
    return built / "ToraClosedLoopNative.ssp"


def _lines(path: Path) -> int:
    return len(path.read_bytes().splitlines()) if path.exists() else 0


def _processes_mentioning(text: str) -> list[int]:
    """PIDs whose command line contains ``text`` (forked sweep workers keep the client's)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    found.append(int(entry.name))
            except OSError:  # gone meanwhile
                pass
    return found


def _start_sweep(arguments: list[str], scratch: Path, probe: bool = False) -> subprocess.Popen:
    """The CLI sweep as a child with its own TMPDIR; SIGINT reaches it as Ctrl-C would
    (a test run in the background may have inherited SIGINT ignored)."""
    head = [sys.executable, "-c", PEAK_PROBE] if probe else [sys.executable, "-m", "orchestrator.tora.cli"]
    return subprocess.Popen([*head, "sweep", *arguments, "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"TMPDIR": str(scratch)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _quick() -> float:
    """Seconds a stop may take: 5 on a quiet machine (about 1 s is typical), up to 4x
    that when the machine runs more than a process per core (the stop's own work is
    a few hundred ms of CPU, which then takes longer to get)."""
    load = os.getloadavg()[0] / len(os.sched_getaffinity(0))
    return 5.0 * min(4.0, max(1.0, load))


def _stop(process: subprocess.Popen, number: int) -> tuple[str, str, float]:
    began = time.monotonic()
    process.send_signal(number)
    try:
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    return out, err, time.monotonic() - began


def test_a_ten_million_point_sweep_stays_small_writes_rows_at_once_and_stops_quickly(native_system, tmp_path):
    scratch, out = tmp_path / "scratch", tmp_path / "huge"
    scratch.mkdir()
    out.mkdir()
    (out / "sweep.csv").write_text("key\nof an earlier sweep\n")
    process = _start_sweep(["--system", str(native_system), "--grid", HUGE_GRID, "--stop-time", "0.01",
                            "--workers", "1", "--out", str(out)], scratch, probe=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and _lines(out / JOURNAL) < 3 and process.poll() is None:
            time.sleep(0.1)
        rows_before_stop = _lines(out / JOURNAL)
        assert rows_before_stop >= 3, "no rows in runs.jsonl within 60 s"
    finally:
        stdout, err, seconds = _stop(process, signal.SIGTERM)
    assert process.returncode == 130, err
    assert err.splitlines() == ["tora-cosim: interrupted (stopped by signal SIGTERM); rows up to the interruption "
                                "are kept"], err
    assert seconds < _quick(), seconds
    peak_mb = int(stdout.split()[-1])
    assert peak_mb < 300, peak_mb
    rows = [json.loads(line) for line in (out / JOURNAL).read_text().splitlines()]
    assert len(rows) >= rows_before_stop and all(row["status"] == "ok" for row in rows)
    assert sorted(row["controller.Ac1"] for row in rows)[:3] == [-2.0, -2 + 1.75 / 9999999, -2 + 2 * (1.75 / 9999999)]
    assert _files(scratch, "*") == []
    assert not (out / "sweep.csv").exists()  # the journal has the rows; no stale table beside it


def test_a_torn_journal_line_does_not_swallow_the_next_row(tmp_path):
    from orchestrator.tora.sweep.journal import Journal

    (tmp_path / JOURNAL).write_bytes(b'{"key": "aaaaaaaaaaaaaaaa", "status": "o')  # a sweep killed mid-write
    journal = Journal(tmp_path)
    journal.append({"key": "b" * 16, "status": "ok"})
    journal.close()
    assert read_journal(tmp_path) == {"b" * 16: {"key": "b" * 16, "status": "ok"}}


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM])
def test_stopping_the_most_workers_allowed_while_they_start_is_quick_and_quiet(native_system, tmp_path, number):
    from orchestrator.tora.sweep.cluster import worker_limit

    workers = min(worker_limit()[0], 8)
    scratch, out = tmp_path / "scratch", tmp_path / "many"
    scratch.mkdir()
    process = _start_sweep(["--system", str(native_system), "--grid", HUGE_GRID, "--stop-time", "0.01",
                            "--workers", str(workers), "--out", str(out)], scratch)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not _files(scratch, "worker-*") and process.poll() is None:
            time.sleep(0.02)  # Dask's scratch folder of the first worker: they are starting
        assert _files(scratch, "worker-*"), "no worker started within 60 s"
    finally:
        _, err, seconds = _stop(process, number)
    assert process.returncode == 130, err
    assert len(err.splitlines()) == 1 and "interrupted" in err, err
    assert seconds < _quick(), seconds
    assert _files(scratch, "*") == []
    time.sleep(0.5)  # killed workers are reaped by init
    assert _processes_mentioning(str(out)) == []


def _cli(arguments: list[str], capsys) -> tuple[int, str]:
    from orchestrator.tora.cli import main

    code = main(["sweep", *arguments, "--no-progress"])
    return code, capsys.readouterr().err.strip()


@pytest.fixture
def no_cluster(monkeypatch):
    """A sweep that tries to start or reach a cluster fails the test at once."""
    import dask.distributed

    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started a cluster")

    monkeypatch.setattr(dask.distributed, "LocalCluster", refuse)
    monkeypatch.setattr(dask.distributed, "Client", refuse)


def test_a_thousand_workers_are_refused_in_one_line(native_system, tmp_path, capsys, no_cluster):
    from orchestrator.tora.sweep.cluster import worker_limit

    code, err = _cli(["--system", str(native_system), "--grid", "plant.m=1,2", "--stop-time", "0.1",
                      "--workers", "1000", "--out", str(tmp_path / "s")], capsys)
    limit = worker_limit()[0]
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"--workers 1000: this machine runs at most {limit} local worker process(es)" in err
    assert not (tmp_path / "s").exists()


def test_the_worker_limit_follows_cores_and_memory(monkeypatch):
    from orchestrator.tora.sweep import cluster
    from orchestrator.tora.sweep.spec import SweepError

    monkeypatch.setattr(cluster, "usable_cores", lambda: 2)
    monkeypatch.setattr(cluster, "available_memory", lambda: 64 * 2**30)
    assert cluster.check_workers(None) == 2 and cluster.check_workers(8) == 8
    with pytest.raises(SweepError, match=r"at most 8 .*\(2 usable core\(s\) x 4\); give --workers 8 or fewer"):
        cluster.check_workers(9)
    monkeypatch.setattr(cluster, "available_memory", lambda: 1 * 2**30)  # room for 2 workers of 400 MiB
    assert cluster.check_workers(2) == 2
    with pytest.raises(SweepError, match=r"at most 2 .*1\.0 GiB of available memory at 400 MiB per worker"):
        cluster.check_workers(3)
    monkeypatch.setattr(cluster, "available_memory", lambda: 100 * 2**20)  # short of memory: one, not none
    assert cluster.check_workers(None) == 1
    for bad in (0, -3):
        with pytest.raises(SweepError, match="--workers must be at least 1"):
            cluster.check_workers(bad)


def test_the_machine_is_read_from_the_system():
    from orchestrator.tora.sweep.cluster import available_memory, usable_cores

    assert usable_cores() == len(os.sched_getaffinity(0))
    meminfo = Path("/proc/meminfo").read_text()
    expected = next(int(line.split()[1]) * 1024 for line in meminfo.splitlines() if line.startswith("MemAvailable:"))
    assert abs(available_memory() - expected) < 256 * 2**20  # read a moment later


@pytest.mark.parametrize("address, reason", [
    ("tcp://127.0.0.1:notaport", "the port is not a number"),
    ("http://127.0.0.1:8786", "unknown scheme 'http'"),
    ("tcp://127.0.0.1", "missing port number"),
    ("tcp://127.0.0.1:0", "port 0 is outside 1-65535"),
    ("tcp://:8786", "no host"),
    ("", "no address"),
])
def test_a_bad_scheduler_address_is_one_line_and_exit_2(native_system, tmp_path, capsys, no_cluster, address,
                                                        reason):
    code, err = _cli(["--system", str(native_system), "--grid", "plant.m=1,2", "--stop-time", "0.1",
                      "--scheduler", address, "--out", str(tmp_path / "s")], capsys)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"tora-cosim: error: --scheduler {address!r}: {reason}") and "tcp://HOST:PORT" in err
    assert not (tmp_path / "s").exists()


# -- the lazy plan ------------------------------------------------------------------------------------------
def test_a_huge_grid_is_planned_without_making_its_runs(native_system):
    import tracemalloc

    import numpy as np

    from orchestrator.tora.sweep import SystemInfo, plan_runs, run_key

    info = SystemInfo.read(native_system)
    tracemalloc.start()
    try:
        began = time.perf_counter()
        plan = plan_runs(info, grid=[("controller.Ac1", "-2:-0.25:10000000"), ("controller.adaptive", "true,false")],
                         stop_time=0.01)
        runs = plan.runs
        last, middle = runs[-1], runs[10_000_001]
        seconds, peak = time.perf_counter() - began, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(plan) == len(runs) == 20_000_000 and plan.duplicates == 0
    assert peak < 2**20 and seconds < 2, (peak, seconds)
    expected = float(np.linspace(-2, -0.25, 10_000_000)[5_000_000])
    assert middle.index == 10_000_001 and middle.grid_position == (5_000_000, 1)
    assert middle.parameters == {"controller.Ac1": expected, "controller.adaptive": False}
    assert middle.key == run_key(middle.parameters, "default", 0.01, 0.001, "gauss-seidel", None, info.digest)
    assert last.parameters == {"controller.Ac1": -0.25, "controller.adaptive": False}


def test_the_nth_run_is_the_nth_of_the_full_product(native_system):
    import numpy as np

    from orchestrator.tora.sweep import SystemInfo, plan_runs, run_key

    info = SystemInfo.read(native_system)
    plan = plan_runs(info, grid=[("plant.m", "1.5:2.5:3"), ("controller.Lambda", "3,4,3.0")],
                     uniform={"controller.Ac1": (-2.0, -1.0)}, samples=3, seed=5, modes="adaptive,non_adaptive",
                     stop_time=0.01)
    unit = np.random.default_rng(5).random((3, 1))
    expected = []
    for m in np.linspace(1.5, 2.5, 3):
        for value in (3.0, 4.0):  # 3.0 repeats 3: run once
            for sample in range(3):
                for mode in ("adaptive", "non_adaptive"):
                    expected.append(({"plant.m": float(m), "controller.Lambda": value,
                                      "controller.Ac1": float(-2.0 + unit[sample, 0]),
                                      "controller.adaptive": mode == "adaptive"}, mode, sample))
    assert len(plan) == len(expected) == 36 and plan.duplicates == 18
    by_index = [plan.runs[i] for i in range(len(plan))]
    assert [run.key for run in by_index] == [run.key for run in plan.runs] == [run.key for run in plan.runs[:]]
    for run, (parameters, mode, sample) in zip(by_index, expected):
        assert (run.parameters, run.mode, run.head["sample"]) == (parameters, mode, sample)
        assert run.key == run_key(parameters, mode, 0.01, 0.001, "gauss-seidel", None, info.digest)


def test_samples_are_drawn_on_demand_across_chunks():
    import numpy as np

    from orchestrator.tora.sweep.plan import Draws

    draws = Draws(11, [("a.x", 0.0, 1.0, False), ("a.y", 2.0, 4.0, True)], {"a.y": 3.0})
    unit = np.random.default_rng(11).random((2 * Draws.CHUNK + 5, 2))
    for sample in (2 * Draws.CHUNK + 4, 0, Draws.CHUNK - 1, Draws.CHUNK, 7):
        values, factors = draws(sample)
        assert values["a.x"] == float(unit[sample, 0])
        assert factors["a.y"] == float(2.0 + 2.0 * unit[sample, 1]) and values["a.y"] == 3.0 * factors["a.y"]


def test_resume_skips_finished_runs_as_it_goes(native_system):
    from orchestrator.tora.sweep import SystemInfo, plan_runs
    from orchestrator.tora.sweep.runner import _Pending

    info = SystemInfo.read(native_system)
    plan = plan_runs(info, grid={"controller.Ac1": HUGE_GRID.partition("=")[2]}, stop_time=0.01)
    finished = {plan.runs[i].key for i in (0, 1, 3, 4)}  # run 2 failed: not among them
    done: dict[int, str] = {}
    pending = _Pending(plan, finished, done)
    assert [next(pending).index for _ in range(3)] == [2, 5, 6]  # the failed run again, then new ones
    assert pending.reused == 4 and done == {i: plan.runs[i].key for i in (0, 1, 3, 4)}
