"""The command line keeps its promises: exit codes, one line without --debug, usage and
"did you mean" for typos, nothing left in the temporary folder; check refuses damaged
results; the default system lives in the user cache.  (The answers that need no FMU and no
child process: tests/unit/test_cli_messages.py.)"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.master import Execution
from orchestrator.observers import CsvWriter
from orchestrator.tora.cli import main
from tests.cli_runs import cli_streams as _cli
from tests.paths import DATA, ROOT

CLI = [sys.executable, "-m", "orchestrator.tora.cli"]


# -- 6. exit codes, --debug, typos, help ------------------------------------------------------------

def test_debug_after_the_subcommand_keeps_exit_2_and_shows_the_traceback(system_file, tmp_path, capsys):
    code, _, err = _cli(["run", "--debug", "--system", str(system_file), "--set", "plant.nope=1",
                         "--output", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "Traceback" in err and err.splitlines()[-1].startswith("tora-cosim: error: plant.nope")


def test_a_variable_typo_gets_a_suggestion(system_file, tmp_path, capsys):
    code, _, err = _cli(["run", "--system", str(system_file), "--set", "controller.lambda=3", "--stop-time", "0.01",
                         "--output", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "(did you mean 'Lambda'?)" in err and len(err.splitlines()) == 1
    code, _, err = _cli(["run", "--system", str(system_file), "--set", "plnat.m=3", "--stop-time", "0.01",
                         "--output", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "(did you mean 'plant'?)" in err


@pytest.mark.parametrize("signal_number", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
@pytest.mark.parametrize("phase", ["loading", "stepping"])
def test_a_stop_signal_while_loading_or_stepping_exits_130_and_cleans_up(system_file, tmp_path, signal_number,
                                                                        phase):
    scratch, out = tmp_path / "scratch", tmp_path / "r.csv"
    scratch.mkdir()
    process = subprocess.Popen([*CLI, "run", "--system", str(system_file), "--stop-time", "30", "--output", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=os.environ | {"TMPDIR": str(scratch)})
    reached = {"loading": lambda: any(scratch.iterdir()),  # the SSP or an FMU is being unpacked
               "stepping": lambda: out.exists() and out.stat().st_size > 10_000}[phase]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not reached():
        time.sleep(0.005)
    process.send_signal(signal_number)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert list(scratch.iterdir()) == []


def test_reproduce_and_its_worker_processes_leave_nothing_in_the_temporary_folder(system_file, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    completed = subprocess.run([*CLI, "reproduce", "--system", str(system_file), "--stop-time", "4.5", "--out",
                                str(tmp_path / "out"), "--no-progress"],
                               capture_output=True, text=True, timeout=300, env=os.environ | {"TMPDIR": str(scratch)})
    assert completed.returncode == 0, completed.stderr
    assert list((tmp_path / "out").rglob("metrics.json")) and (tmp_path / "out" / "summary.md").exists()
    assert not (tmp_path / "out" / "INCOMPLETE").exists()  # a finished reproduce removes its marker
    assert [p.name for p in scratch.iterdir()] == []


# -- stop signals at start-up and in reproduce's report phases (issue 24, items 3 and 4) -------------

STOP_SIGNALS = [signal.SIGTERM, signal.SIGHUP, signal.SIGINT]
CONSOLE_SCRIPT = Path(sys.executable).parent / "tora-cosim"

#: Calls the installed console script's entry point as the script does and reports the
#: modules imported between the script's first line and the handler for signal argv[1]
#: (``signal.signal`` goes through ``_signal.signal``).
HANDLER_PROBE = """
import _signal, importlib.metadata, os, sys
module, _, attribute = importlib.metadata.entry_points(group="console_scripts")["tora-cosim"].value.partition(":")
wanted, before, install = int(sys.argv[1]), set(sys.modules), _signal.signal
def recording(number, handler):
    if number == wanted:
        os.write(1, " ".join(sorted(set(sys.modules) - before)).encode() + b"\\n")
        os._exit(0)
    return install(number, handler)
_signal.signal = recording
sys.argv = ["tora-cosim", "check", "no-such-result.csv"]
getattr(__import__(module, fromlist=[attribute]), attribute)()
"""


@pytest.mark.parametrize("signal_number", STOP_SIGNALS, ids=lambda number: signal.Signals(number).name)
def test_the_console_script_handles_stop_signals_before_importing_anything_heavy(signal_number):
    """Before the fix the handlers came after argparse, logging and the master's modules
    (~150 ms: SIGTERM 143 without a message, Ctrl-C a traceback); SIGINT kept Python's."""
    completed = subprocess.run([sys.executable, "-c", HANDLER_PROBE, str(int(signal_number))], capture_output=True,
                               text=True, timeout=60)
    assert completed.returncode == 0 and completed.stdout, f"no handler for {signal_number!r}: {completed.stderr}"
    assert set(completed.stdout.split()) <= {"orchestrator", "orchestrator.tora", "orchestrator.tora.entry"}


def _numpy_like(step=None):
    """A stand-in for numpy's import: a stop signal arrives in its C code, which turns
    the KeyboardInterrupt into an ImportError."""
    def interrupted(*args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler runs here
        except KeyboardInterrupt as error:
            raise ImportError('PyCapsule_Import could not import module "datetime"') from error
        raise AssertionError("no KeyboardInterrupt")
    return interrupted


@pytest.mark.parametrize("where", ["parser", "command"])
def test_a_stop_signal_that_an_import_turns_into_another_error_is_still_an_interruption(where, monkeypatch, capsys):
    """Seen before the fix: 60 lines of numpy's ImportError and exit 1 for a SIGTERM while
    the sweep's parser imported numpy."""
    import orchestrator.tora.cli as cli

    if where == "parser":
        monkeypatch.setattr(cli, "COMMANDS", [*cli.COMMANDS, _numpy_like()])
    else:
        monkeypatch.setattr(cli, "_check", _numpy_like())
    code, _, err = _cli(["check", "no-such-result.csv"], capsys)
    assert code == 130 and err.startswith("tora-cosim: interrupted (stopped by signal SIGTERM)"), err
    assert len(err.splitlines()) == 1


def _catches(pid: int, number: int) -> bool:
    """Whether the process has a handler for the signal (its SigCgt mask in /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (number - 1) & 1)
    return False


@pytest.mark.parametrize("signal_number", STOP_SIGNALS, ids=lambda number: signal.Signals(number).name)
def test_a_stop_signal_in_the_first_moments_exits_130_with_one_line(system_file, tmp_path, signal_number):
    """From the moment the console script's entry has its handlers (SIGTERM and SIGHUP caught,
    which Python itself never catches; it installs them one after the other), through the
    imports, parsing and the run's start."""
    for delay in (0, 0.005, 0.02, 0.05, 0.1, 0.2):
        process = subprocess.Popen([sys.executable, str(CONSOLE_SCRIPT), "run", "--system", str(system_file),
                                    "--stop-time", "30", "--no-progress", "--output", str(tmp_path / "r.csv")],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while not (_catches(process.pid, signal.SIGTERM) and _catches(process.pid, signal.SIGHUP)) \
                and time.monotonic() < deadline:
            time.sleep(0.0005)
        time.sleep(delay)
        process.send_signal(signal_number)
        sent = time.monotonic()
        _, err = process.communicate(timeout=60)
        assert process.returncode == 130 and time.monotonic() - sent < 2, (delay, process.returncode, err)
        assert err.startswith("tora-cosim: interrupted") and len(err.splitlines()) == 1, (delay, err)


@pytest.mark.parametrize("place", ["weakref-callback", "elementtree-accelerator"])
def test_a_stop_that_python_or_a_library_swallows_still_stops_the_run_at_its_first_step(system_file, tmp_path, place):
    """SIGHUP raised where its KeyboardInterrupt used to vanish (tests/data/inject_stop.py):
    the run went on to the end and the command exited 0."""
    completed = subprocess.run([sys.executable, str(DATA / "inject_stop.py"), place, "run", "--system", str(system_file),
                                "--stop-time", "30", "--no-progress", "--output", str(tmp_path / "r.csv")],
                               capture_output=True, text=True, timeout=120)
    err = completed.stderr.strip()
    assert completed.returncode == 130, (completed.returncode, err)
    assert err.splitlines() == [err] and "stopped by signal SIGHUP at t = 0.001 s" in err, err


def _reproduce(system_file, out: Path, scratch: Path, stop_time: str = "1", **popen) -> subprocess.Popen:
    return subprocess.Popen([*CLI, "reproduce", "--system", str(system_file), "--stop-time", stop_time, "--scenario",
                             "independent", "--out", str(out), "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"TMPDIR": str(scratch)}, **popen)


def _wait_for(process: subprocess.Popen, reached, what: str) -> None:
    deadline = time.monotonic() + 240
    while not reached():
        assert process.poll() is None and time.monotonic() < deadline, f"reproduce ended before {what}"
        time.sleep(0.01)


def _stopped_incomplete(process: subprocess.Popen, out: Path, send) -> str:
    """Send the signal; assert exit 130 within 2 s, one line, and the folder marked incomplete."""
    send()
    sent = time.monotonic()
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and time.monotonic() - sent < 2, (process.returncode, time.monotonic() - sent, err)
    assert err.startswith("tora-cosim: interrupted") and len(err.splitlines()) == 1 and "incomplete" in err, err
    assert "interrupted" in (out / "INCOMPLETE").read_text()
    assert not (out / "summary.md").exists() and not list(out.rglob("metrics.json"))
    return err


@pytest.mark.parametrize("phase,signal_number,to_group", [
    ("comparison", signal.SIGTERM, False),  # the compromise controller's runs, in the parent process
    ("figures", signal.SIGHUP, False),  # drawn in worker processes the signal does not reach
    ("figures", signal.SIGINT, True),  # Ctrl-C: the whole process group
], ids=["comparison-SIGTERM", "figures-SIGHUP", "figures-Ctrl-C"])
def test_a_stop_signal_in_reproduces_report_phases_stops_it_within_2_s(system_file, tmp_path, phase, signal_number,
                                                                        to_group):
    """Before the fix the signal was answered 4-28 s later, with exit 0 and a complete summary.md."""
    out, scratch = tmp_path / "out", tmp_path / "scratch"
    scratch.mkdir()
    process = _reproduce(system_file, out, scratch, start_new_session=to_group)
    folder = out / "independent"
    reached = {"comparison": lambda: (folder / "comparison" / "compromise_non_adaptive.csv").exists(),
               "figures": lambda: any(folder.glob("fig*.pdf"))}[phase]
    _wait_for(process, reached, f"the {phase}")
    send = (lambda: os.killpg(process.pid, signal_number)) if to_group else (lambda: process.send_signal(signal_number))
    _stopped_incomplete(process, out, send)
    assert list(scratch.iterdir()) == [] and not list(out.rglob(".*.part"))  # no half-drawn figure either


def test_a_rerun_into_a_complete_folder_leaves_no_old_summary_beside_new_partial_runs(system_file, tmp_path):
    """A complete folder's report products (names as a finished reproduce writes them) and
    old runs; the rerun is stopped while its co-simulations write the new CSVs."""
    out, scratch = tmp_path / "out", tmp_path / "scratch"
    folder = out / "independent"
    (folder / "comparison").mkdir(parents=True)
    scratch.mkdir()
    old = b"old run\n"
    for name in ("summary.md", "independent/metrics.json", "independent/fig03_tracking_of_q1.png",
                 "independent/fig03_tracking_of_q1.pdf", "independent/fig15_contraction_per_slot.png",
                 "independent/non_adaptive.csv", "independent/adaptive.csv", "independent/comparison/comparison.json",
                 "independent/comparison/comparison.md", "independent/comparison/comparison_errors.png",
                 "independent/comparison/compromise_ssgfpt.csv"):
        (out / name).write_bytes(old)
    process = _reproduce(system_file, out, scratch, stop_time="3")

    def new_rows() -> bool:
        runs = [folder / "non_adaptive.csv", folder / "adaptive.csv"]
        return any(path.exists() and path.stat().st_size > 100 and not path.read_bytes().startswith(old)
                   for path in runs)

    _wait_for(process, new_rows, "its runs")
    _stopped_incomplete(process, out, lambda: process.send_signal(signal.SIGTERM))
    left = [path.relative_to(out).as_posix() for path in out.rglob("*") if path.is_file()]
    assert not [name for name in left if name.endswith((".png", ".pdf", ".json", ".md"))], left
    assert not [path for path in out.rglob("*.csv") if path.read_bytes().startswith(old)], left


def test_an_interrupted_stability_map_leaves_no_old_map_beside_the_marker(system_file, tmp_path, monkeypatch):
    """The map's folder follows the same rule as reproduce's: old CSV and figures removed
    before the runs, INCOMPLETE left by an interruption (here while its Dask runs go)."""
    import orchestrator.tora.sweep.cluster as cluster_module
    from orchestrator.tora.stability import stability_map

    class Interrupted:
        def __init__(self, *args):
            self.client = self

        def map(self, *args, **kwargs):
            raise KeyboardInterrupt("stopped by signal SIGTERM")

        def close(self):
            pass

    folder = tmp_path / "stability_map"
    folder.mkdir()
    for name in ("stability_map.csv", "stability_map.png", "stability_map.pdf"):
        (folder / name).write_text("an earlier map")
    monkeypatch.setattr(cluster_module, "Cluster", Interrupted)
    with pytest.raises(KeyboardInterrupt, match="incomplete"):
        stability_map(tmp_path, system=system_file, gains="-3:-1:2", factors="1.25:1.75:2", stop_time=1.0)
    assert [path.name for path in folder.iterdir()] == ["INCOMPLETE"]
    assert "interrupted (stopped by signal SIGTERM) while running the map's co-simulations" in (
        folder / "INCOMPLETE").read_text()


def test_an_unwritable_out_folder_is_one_line(system_file, tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    code, _, err = _cli(["build", "--out", str(tmp_path / "file" / "sub")], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err and str(tmp_path / "file") in err


# -- 7. check ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_run(system_file, tmp_path_factory) -> Path:
    """A 2 s run of the default scenario."""
    out = tmp_path_factory.mktemp("short") / "short.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "2", "--output", str(out), "--no-progress"]) == 0
    return out


def _damaged(short_run: Path, tmp_path: Path, case: str) -> Path:
    lines = short_run.read_bytes().split(b"\n")[:-1]
    target = tmp_path / f"{case.replace(' ', '_')}.csv"
    if case == "torn last line":
        data = b"\n".join(lines) + b"\n" + lines[-1][: len(lines[-1]) // 2]
    elif case == "missing field":
        lines[10] = lines[10].rsplit(b",", 1)[0]
        data = b"\n".join(lines) + b"\n"
    elif case == "duplicated row":
        data = b"\n".join(lines[:10] + [lines[9]] + lines[10:]) + b"\n"
    else:  # time going back
        lines[5], lines[6] = lines[6], lines[5]
        data = b"\n".join(lines) + b"\n"
    target.write_bytes(data)
    return target


@pytest.mark.parametrize("case, reason", [
    ("torn last line", "is incomplete"),
    ("missing field", "line 11 has"),
    ("duplicated row", "the time does not increase from line 10 to line 11"),
    ("time going back", "the time does not increase from line 6 to line 7"),
])
def test_check_refuses_a_malformed_result_with_exit_2(short_run, tmp_path, capsys, case, reason):
    bad = _damaged(short_run, tmp_path, case)
    code, _, err = _cli(["check", str(bad), "--scenario", "independent", "--overlap"], capsys)
    assert code == 2 and reason in err and str(bad) in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("option, value", [("--atol", "nan"), ("--atol", "-1"), ("--rtol", "inf"), ("--rtol", "-0.1")])
def test_invalid_tolerances_are_bad_input(short_run, capsys, option, value):
    code, _, err = _cli(["check", str(short_run), "--scenario", "independent", "--overlap", option, value], capsys)
    assert code == 2 and f"{option} " in err and "a tolerance must be a finite number >= 0" in err


def test_a_short_run_checks_against_the_overlap_of_the_references(short_run, capsys):
    code, _, err = _cli(["check", str(short_run), "--scenario", "independent"], capsys)
    assert code == 2 and re.search(r"covers 0\.\.2 s, the reference 0\.\.[0-9.]+ s; check the overlapping part with"
                                   r" --overlap", err), err
    code, out, _ = _cli(["check", str(short_run), "--scenario", "independent", "--overlap"], capsys)
    assert code == 0, out
    assert "note: compared on the overlap 0..2 s only" in out and out.strip().endswith("check passed")


@pytest.mark.parametrize("scenario", ["independent", "near-consistent"])
def test_a_short_run_finds_its_scenario_on_the_overlap(system_file, tmp_path, capsys, scenario):
    """Without --scenario the set is told by the qN columns, compared where the run has rows
    (docs/errors.md's smoke check: a 3 s run, check --overlap)."""
    from orchestrator.tora.scenarios import OVERRIDES

    out = tmp_path / "short.csv"
    settings = [item for name, value in OVERRIDES[scenario].items() for item in ("--set", f"{name}={value}")]
    assert main(["run", "--system", str(system_file), "--stop-time", "3", *settings, "--output", str(out),
                 "--no-progress"]) == 0
    capsys.readouterr()
    code, text, err = _cli(["check", str(out), "--overlap"], capsys)
    assert code == 0, err
    assert f"references/{scenario}/adaptive/" in text and text.strip().endswith("check passed")


def test_a_run_on_another_step_is_told_why_its_scenario_is_unknown(system_file, tmp_path, capsys):
    out = tmp_path / "coarse.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "1", "--step-size", "0.002", "--output", str(out),
                 "--no-progress"]) == 0
    capsys.readouterr()
    code, _, err = _cli(["check", str(out), "--overlap"], capsys)
    assert code == 2 and "its rows are 0.002 s apart" in err and "--scenario" in err, err


def test_a_run_written_every_10_ms_checks_at_its_own_rows(system_file, tmp_path, capsys):
    out = tmp_path / "thin.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "5", "--output-interval", "0.01",
                 "--output", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    code, text, err = _cli(["check", str(out)], capsys)
    assert code == 0, text + err
    assert "compared at the result's 501 rows" in text and text.strip().endswith("check passed")
    changed = tmp_path / "changed.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "5", "--output-interval", "0.01",
                 "--set", "plant.m=2.001", "--output", str(changed), "--no-progress"]) == 0
    capsys.readouterr()
    code, text, _ = _cli(["check", str(changed)], capsys)
    assert code == 1 and "check FAILED" in text


def test_a_changed_short_run_still_fails_on_the_overlap(system_file, tmp_path, capsys):
    out = tmp_path / "changed.csv"
    assert main(["run", "--system", str(system_file), "--stop-time", "2", "--set", "plant.m=2.5", "--output", str(out),
                 "--no-progress"]) == 0
    code, text, _ = _cli(["check", str(out), "--scenario", "independent", "--overlap"], capsys)
    assert code == 1 and "check FAILED" in text


# -- 8. where things are built; the CSV header ----------------------------------------------------------

def test_the_api_builds_its_default_system_in_the_user_cache_not_the_working_folder(tmp_path):
    from orchestrator import __version__

    work, cache = tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    script = ("from orchestrator.api import simulate\n"
              "frame = simulate(stop_time=0.01)\nprint(len(frame))")
    completed = subprocess.run([sys.executable, "-c", script], cwd=work, capture_output=True, text=True, timeout=600,
                               env=os.environ | {"XDG_CACHE_HOME": str(cache), "PYTHONPATH": str(ROOT)})
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == "11"
    assert list(work.iterdir()) == []  # no out/ (nor anything else) in the caller's folder
    folder = cache / "tora-cosim" / __version__ / "build"
    assert (folder / "ToraClosedLoop.ssp").exists() and (folder / "sources.sha256").exists()


def test_a_quote_in_an_instance_name_keeps_the_header_readable(built, tmp_path):
    from orchestrator.fmu_slave import FmuSlave

    name = 'my "plant", a copy'
    slave = FmuSlave(built / "ToraPlant.fmu", name)
    try:
        out = tmp_path / "quoted.csv"
        execution = Execution([slave], [], 0.001, observers=[CsvWriter(out)])
        execution.setup(0.01)
        execution.initialize()
        execution.run()
    finally:
        slave.free()
    frame = pd.read_csv(out)
    assert f"{name}.q1" in frame.columns and len(frame) == 11
    assert np.isfinite(frame[f"{name}.q1"]).all()


def test_after_an_interruption_finalizer_noise_stays_quiet(tmp_path):
    """A stop signal inside zipfile's write of an entry leaves a ZipFile that complains when
    it is freed ("Can't close the ZIP file while there is an open writing handle", seen in
    an interrupted build); after the command's interruption line nothing more is printed.
    The control: the same object freed without an interruption is reported."""
    script = (
        "import sys, zipfile\n"
        "import orchestrator.tora.cli as cli\n"
        "from orchestrator.stopping import quiet_finalizers\n"
        "def half_written():\n"
        "    archive = zipfile.ZipFile(sys.argv[1], 'w')\n"
        "    archive._writing = True  # what a signal inside an entry's close leaves\n"
        "if sys.argv[2] == 'interrupted':\n"
        "    quiet_finalizers()\n"
        "half_written()\n"
        "import gc; gc.collect()\n"
    )
    for state, quiet in (("interrupted", True), ("normal", False)):
        completed = subprocess.run([sys.executable, "-c", script, str(tmp_path / f"{state}.zip"), state],
                                   capture_output=True, text=True, timeout=60, env=os.environ | {"PYTHONPATH": str(ROOT)})
        assert ("Exception ignored" in completed.stderr) is not quiet, (state, completed.stderr)
