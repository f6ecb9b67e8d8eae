"""Bad input gets a clear error; faults lose no data; resources stay bounded."""

import math
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.fmu_slave import FmuRefused, FmuSlave
from orchestrator.master import Execution, StepFailed
from orchestrator.ssp import ComponentSpec, SystemSpec, write_ssp
from orchestrator.tora.cli import main
from tests import sigmoids
from tests.helpers import plain_pythonfmu
from tests.paths import DATA

CLI = [sys.executable, "-m", "orchestrator.tora.cli"]


def initialized(fmu: Path, name: str, values: dict, inputs=()):
    """An FmuSlave set up with start values and taken through initialization."""
    slave = FmuSlave(fmu, name)
    slave.bind(np.zeros(len(slave.output_names)), list(inputs))
    slave.setup(0.0, 10.0)
    slave.set_start_values(values)
    slave.enter_initialization()
    slave.exit_initialization()
    return slave


# -- 1. parameter validation in the FMUs ----------------------------------------------------

PLANT_BAD = [("m", -1.0), ("M", 0.0), ("L", math.nan), ("Theta", -math.inf), ("rtol", 0.0), ("atol", 1.0),
             ("q1_0", math.inf)]
CONTROLLER_BAD = [("Kc", 0.0), ("Dc", -1.0), ("Jc", math.nan), ("slot1", 0.0), ("tau_na", -0.1), ("slot3", 0.001),
                  ("Lambda", math.inf), ("M_a", 0.0), ("Q1_max", -5.0), ("response_delay", -1),
                  ("qN2_omega", math.nan)]


@pytest.mark.parametrize("name, value", PLANT_BAD)
def test_plant_refuses_meaningless_parameters_by_name(built, name, value):
    with pytest.raises(FmuRefused, match=rf"plant: fmi2ExitInitializationMode returned fmi2Fatal: {name} = "):
        initialized(built / "ToraPlant.fmu", "plant", {name: value})


@pytest.mark.parametrize("name, value", CONTROLLER_BAD)
def test_controller_refuses_meaningless_parameters_by_name(built, name, value):
    with pytest.raises(FmuRefused, match=rf"fmi2Fatal: {name} = .*must be"):
        initialized(built / "SsgfptController.fmu", "controller", {name: value})


def test_controller_refuses_ssgfpt_parameters_without_a_unique_fixed_point(built):
    """A random draw of (Kc, Dc, Jc) (about 2 % of draws have three fixed points,
    controller/ssgfpt.py); that it has three is counted here by an independent sign
    scan of F(x) - x (tests/sigmoids.py), not by the controller's fixed_points()."""
    values = {"Kc": 0.3639211765245108, "Dc": 0.19440193583908325, "Jc": 0.025206178329937177}
    assert sigmoids.count_fixed_points(values["Kc"], values["Dc"], values["Jc"]) == 3
    with pytest.raises(FmuRefused, match="3 fixed points"):
        initialized(built / "SsgfptController.fmu", "controller", values)


def test_a_tunable_parameter_set_during_the_run_is_checked(built):
    slave = initialized(built / "ToraPlant.fmu", "plant", {})
    slave.set_values({"rtol": 1e-9})  # in range: taken over
    with pytest.raises(FmuRefused, match=r"setting rtol = -1.0 returned fmi2Fatal: rtol = -1.0: must be in"):
        slave.set_values({"rtol": -1.0})
    slave.free()  # safe: the master does not free an instance after fmi2Fatal


@pytest.mark.parametrize("model, name", [("ToraPlant", "m"), ("SsgfptController", "Kc")])
def test_a_fixed_parameter_cannot_change_after_initialization(built, model, name):
    slave = initialized(built / f"{model}.fmu", "x", {})
    with pytest.raises(FmuRefused, match=f"{name} is a fixed parameter"):
        slave.set_values({name: 1.5})
    slave.free()


def test_fmpy_simulate_with_a_bad_parameter_exits_with_a_readable_error(built):
    environment = {k: v for k, v in os.environ.items() if k != "TORA_COSIM_FMU_STDERR"}
    completed = subprocess.run(
        [sys.executable, "-m", "fmpy", "simulate", str(built / "ToraPlant.fmu"), "--stop-time", "1",
         "--start-values", "m", "-1"],
        capture_output=True, text=True, timeout=120, env=environment,
    )
    assert completed.returncode > 0  # an exit status, not a signal (a segfault would be negative)
    assert "m = -1.0: must be > 0" in completed.stderr


# -- 2. runtime faults ------------------------------------------------------------------------

def test_non_finite_measurement_stops_the_controller_with_its_name(built):
    slave = initialized(built / "SsgfptController.fmu", "controller", {"dq2": math.nan})
    with pytest.raises(StepFailed, match=r"controller returned fmi2Error at t = 0.*input dq2 = nan"):
        slave.do_step(0.0, 0.001)
    slave.free()


def test_non_finite_torque_stops_the_plant_with_the_time(built):
    slave = initialized(built / "ToraPlant.fmu", "plant", {"Q1": math.inf})
    with pytest.raises(StepFailed, match=r"plant returned fmi2Error at t = 0\b.*non-finite input"):
        slave.do_step(0.0, 0.001)
    slave.free()


def test_q3_law_near_a_horizontal_beam_saturates_and_says_so(built):
    values = {"slot1": 0.001, "slot2": 0.001, "tau_na": 0.0, "q1": math.pi / 2, "Q1_max": 250.0}
    slave = initialized(built / "SsgfptController.fmu", "controller", values)
    slave.do_step(0.002, 0.001)  # the q3 slot
    slave.read_outputs()
    q1 = slave.outputs[slave.output_names.index("Q1")]
    assert abs(q1) == 250.0
    assert any(status == 1 and "saturated at Q1_max = 250.0" in text for status, text in slave.messages)
    slave.free()


# -- 3. master errors: one line, exit 2 --------------------------------------------------------

def _edited_fmu(source: Path, target: Path, edit) -> Path:
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            dst.writestr(item, data)
    return target


def _run_cli(arguments, capsys):
    code = main(arguments)
    err = capsys.readouterr().err.strip()
    return code, err


def _bad_files(built: Path, tmp: Path) -> dict[str, tuple[Path, str]]:
    plant = built / "ToraPlant.fmu"
    not_fmu = tmp / "notes.fmu"
    with zipfile.ZipFile(not_fmu, "w") as archive:
        archive.writestr("readme.txt", "hello")
    truncated = tmp / "truncated.fmu"
    truncated.write_bytes(plant.read_bytes()[: 20_000])
    return {
        "missing": (tmp / "nothing.fmu", "no such file"),
        "not a zip": ((tmp / "text.fmu"), "not a zip archive"),
        "zip without model description": (not_fmu, "no modelDescription.xml"),
        "truncated": (truncated, "not an FMU"),
        "model exchange only": (
            _edited_fmu(plant, tmp / "me.fmu", lambda x: x.replace("<CoSimulation", "<ModelExchange")),
            "model exchange only",
        ),
        "FMI 1.0": (_edited_fmu(plant, tmp / "v1.fmu", lambda x: x.replace('fmiVersion="2.0"', 'fmiVersion="1.0"')),
                    "an FMI 1.0 FMU"),
        "FMI 3.0": (_edited_fmu(plant, tmp / "v3.fmu", lambda x: x.replace('fmiVersion="2.0"', 'fmiVersion="3.0"')),
                    "an FMI 3.0 FMU"),
    }


@pytest.mark.parametrize(
    "case",
    ["missing", "not a zip", "zip without model description", "truncated", "model exchange only", "FMI 1.0", "FMI 3.0"],
)
def test_a_bad_fmu_is_a_one_line_error(built, system_file, tmp_path, capsys, case):
    (tmp_path / "text.fmu").write_text("just text")
    path, message = _bad_files(built, tmp_path)[case]
    code, err = _run_cli(["run", "--system", str(system_file), "--plant", str(path), "--stop-time", "0.1",
                          "--output", str(tmp_path / "x.csv")], capsys)
    assert code == 2 and message in err and str(path) in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def _rewrite_ssp(system_file: Path, target: Path, edit=lambda ssd: ssd, drop=()) -> Path:
    with zipfile.ZipFile(system_file) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if item.filename in drop:
                continue
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            dst.writestr(item, data)
    return target


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing FMU", "refers to 'resources/ToraPlant.fmu', which is not in the archive"),
        ("unknown variable", "plant has no output 'q9'"),
        ("type mismatch", "type mismatch, Integer -> Real"),
        ("not XML", "invalid SystemStructure.ssd"),
        ("not a zip", "not an SSP (not a zip archive)"),
    ],
)
def test_a_broken_system_file_is_a_one_line_error(system_file, tmp_path, capsys, case, message):
    bad = tmp_path / "bad.ssp"
    if case == "missing FMU":
        _rewrite_ssp(system_file, bad, drop={"resources/ToraPlant.fmu"})
    elif case == "unknown variable":
        _rewrite_ssp(system_file, bad, lambda s: s.replace('startElement="plant" startConnector="q1"',
                                                           'startElement="plant" startConnector="q9"'))
    elif case == "type mismatch":
        _rewrite_ssp(system_file, bad, lambda s: s.replace('startElement="controller" startConnector="Q1"',
                                                           'startElement="controller" startConnector="active_axis"'))
    elif case == "not XML":
        _rewrite_ssp(system_file, bad, lambda s: s[: len(s) // 2])
    else:
        bad.write_bytes(b"\x00\x01 not a zip")
    code, err = _run_cli(["run", "--system", str(bad), "--stop-time", "0.1", "--output", str(tmp_path / "x.csv")],
                         capsys)
    assert code == 2 and message in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_debug_shows_the_traceback(system_file, tmp_path):
    completed = subprocess.run(
        [*CLI, "--debug", "run", "--system", str(system_file), "--set", "plant.nope=1", "--stop-time", "0.1",
         "--output", str(tmp_path / "x.csv")],
        capture_output=True, text=True, timeout=120,
    )
    assert completed.returncode != 0 and "Traceback" in completed.stderr


# -- an FMU failing mid-run --------------------------------------------------------------------

@pytest.fixture(scope="module")
def faulty_system(tmp_path_factory):
    out = tmp_path_factory.mktemp("faulty")
    fmu = plain_pythonfmu(DATA / "faulty_slave.py", out / "fmu")  # exit hook disarmed: no abort at exit
    return write_ssp(out / "Faulty.ssp", SystemSpec("Faulty", [ComponentSpec("faulty", fmu)], [], step_size=0.01))


@pytest.mark.parametrize("mode, status", [(1, "fmi2Discard"), (2, "fmi2Fatal")])
def test_an_fmu_failing_mid_run_stops_the_master_and_keeps_the_rows(faulty_system, tmp_path, mode, status):
    out = tmp_path / "rows.csv"
    completed = subprocess.run(
        [*CLI, "run", "--system", str(faulty_system), "--stop-time", "1", "--set", f"faulty.mode={mode}",
         "--output", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert completed.returncode == 1
    assert f"faulty returned {status} at t = 0.5" in completed.stderr
    frame = pd.read_csv(out)
    assert len(frame) == 51 and frame["time"].iloc[-1] == pytest.approx(0.5)


# -- 4. no lost rows ---------------------------------------------------------------------------

def _assert_complete_rows(path: Path):
    lines = path.read_bytes().split(b"\n")
    assert lines[-1] == b"", "the file ends inside a row"
    header = lines[0].split(b",")
    for line in lines[1:-1]:
        fields = line.split(b",")
        assert len(fields) == len(header)
        [float(f) for f in fields]
    return len(lines) - 2


def test_sigkill_at_any_moment_leaves_only_complete_rows(system_file, tmp_path):
    """Killed at several moments after its first rows are written (so that the moments
    fall inside the run on a machine of any load)."""
    counts = []
    for delay in (0.0, 0.1, 0.3, 0.6):
        out = tmp_path / f"killed_{delay}.csv"
        process = subprocess.Popen([*CLI, "run", "--system", str(system_file), "--stop-time", "30", "--output",
                                    str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (out.exists() and out.stat().st_size > 1000):
            time.sleep(0.01)
        time.sleep(delay)
        process.kill()
        process.wait(timeout=30)
        counts.append(_assert_complete_rows(out) if out.exists() else 0)
    assert max(counts) > 0


def test_ctrl_c_stops_cleanly_with_the_rows_so_far(system_file, tmp_path):
    out = tmp_path / "interrupted.csv"
    process = subprocess.Popen([*CLI, "run", "--system", str(system_file), "--stop-time", "30", "--output", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out.exists() and out.stat().st_size > 10_000):
        time.sleep(0.05)  # interrupt a run that is really stepping
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "interrupted" in err and "rows up to the interruption are kept" in err and "Traceback" not in err
    rows = _assert_complete_rows(out)
    assert 0 < rows < 30001


# -- 5. resources ---------------------------------------------------------------------------------

CYCLES = r"""
import os, sys, numpy as np
from orchestrator.fmu_slave import FmuSlave

def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS"):
            return int(line.split()[1]) / 1024

path = sys.argv[1]
marks = {}
for i in range(1, 1001):
    slave = FmuSlave(path, "x")
    slave.bind(np.zeros(len(slave.output_names)), [])
    slave.setup(0.0, 1.0)
    slave.set_start_values({})
    slave.enter_initialization()
    slave.exit_initialization()
    for k in range(3):
        slave.do_step(k * 0.001, 0.001)
        slave.read_outputs()
    slave.terminate()
    slave.free()
    if i in (100, 1000):
        marks[i] = (rss_mb(), len(os.listdir("/proc/self/fd")), len(sys.path))
print(marks[100][0], marks[1000][0], marks[100][1], marks[1000][1], marks[100][2], marks[1000][2])
"""


@pytest.mark.parametrize("model", ["ToraPlant", "SsgfptController"])
def test_a_thousand_instantiate_step_free_cycles_stay_bounded(built, model):
    completed = subprocess.run([sys.executable, "-c", CYCLES, str(built / f"{model}.fmu")],
                               capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    rss_100, rss_1000, fds_100, fds_1000, path_100, path_1000 = map(float, completed.stdout.split())
    assert rss_1000 - rss_100 < 8.0  # MB over 900 cycles (pythonfmu itself keeps ~1 kB per instance)
    assert fds_1000 == fds_100
    assert path_1000 == path_100


def test_two_instances_of_one_fmu_keep_separate_state(built):
    """Same FMU twice in one process, different masses and torques: each equals its solo run."""
    plant = built / "ToraPlant.fmu"

    def run(instances):
        slaves = [FmuSlave(plant, name) for name in instances]
        execution = Execution(slaves, [], 0.001)
        execution.setup(0.5, instances)
        execution.initialize()
        execution.run()
        values = {s.name: s.outputs.copy() for s in slaves}
        for slave in slaves:
            slave.free()
        return values

    settings = {"a": {"m": 2.0, "Q1": 1.0}, "b": {"m": 3.0, "Q1": -2.0}}
    together = run(settings)
    alone_a = run({"a": settings["a"]})
    alone_b = run({"b": settings["b"]})
    assert np.array_equal(together["a"], alone_a["a"]) and np.array_equal(together["b"], alone_b["b"])
    assert not np.array_equal(together["a"], together["b"])


def test_temporary_folders_are_removed_when_the_process_ends(system_file, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    completed = subprocess.run(
        [*CLI, "run", "--system", str(system_file), "--stop-time", "0.2", "--output", str(tmp_path / "r.csv")],
        capture_output=True, text=True, timeout=120, env=os.environ | {"TMPDIR": str(scratch)},
    )
    assert completed.returncode == 0, completed.stderr
    assert list(scratch.iterdir()) == []
