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
from tests.helpers import DATA, pythonfmu_build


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
    while time.monotonic() < deadline and not _files(scratch, "tora-fmu-*"):
        time.sleep(0.1)  # the workers have extracted the FMUs: runs are going
    assert _files(scratch, "tora-fmu-*"), "the sweep never started its runs"
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=90)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert _files(scratch, "*") == []
