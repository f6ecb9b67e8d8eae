"""The tora-cosim command line: build, run, summaries, one-line errors."""

import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.tora.cli import main


def test_build_writes_the_fmus_and_the_system(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path / "b")]) == 0
    for name in ("ToraPlant.fmu", "SsgfptController.fmu", "ToraClosedLoop.ssp"):
        assert (tmp_path / "b" / name).exists()


def test_run_writes_a_cross_check_csv_and_a_summary(system_file, tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["run", "--system", str(system_file), "--stop-time", "0.5", "--set", "controller.Lambda=5",
                 "--set", "controller.adaptive=false", "--output", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "RMS tracking error" in text and "real-time factor" in text
    header = out.read_text().splitlines()[0]
    assert header.startswith('"time","controller.Q1"') and '"plant.ddq3"' in header
    frame = pd.read_csv(out)
    assert len(frame) == 501 and frame["time"].iloc[-1] == pytest.approx(0.5)
    assert set(frame["controller.adaptivity_on"]) == {0}


def test_set_changes_the_run(system_file, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "0.2", "--output", str(a)]) == 0
    assert main(["run", "--system", str(system_file), "--stop-time", "0.2", "--set", "plant.q1_0=0.1",
                 "--output", str(b)]) == 0
    assert pd.read_csv(b)["plant.q1"].iloc[0] == 0.1 != pd.read_csv(a)["plant.q1"].iloc[0]


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--set", "plant.nope=1"], "plant.nope: no such variable"),
        (["--set", "nobody.m=1"], "no instance 'nobody'"),
        (["--set", "plant.m"], "expected INSTANCE.VARIABLE=VALUE"),
        (["--set", "controller.adaptive=maybe"], "not a Boolean"),
        (["--stop-time", "0.0005"], "whole number"),
        (["--system", "/no/such/file.ssp"], "no such file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(system_file, tmp_path, capsys, arguments, message):
    if "--system" not in arguments:
        arguments = ["--system", str(system_file), "--stop-time", "0.1", *arguments]
    code = main(["run", "--output", str(tmp_path / "x.csv"), *arguments])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_the_command_runs_and_exits_cleanly_in_its_own_process(system_file, tmp_path):
    """A whole process: the FMUs' libraries stay loaded until exit, which must not crash."""
    for attempt in range(3):
        completed = subprocess.run(
            [sys.executable, "-m", "orchestrator.tora.cli", "run", "--system", str(system_file), "--stop-time", "2",
             "--output", str(tmp_path / f"run{attempt}.csv")],
            capture_output=True, text=True, timeout=300,
        )
        assert completed.returncode == 0, completed.stderr
        assert "RMS tracking error" in completed.stdout
