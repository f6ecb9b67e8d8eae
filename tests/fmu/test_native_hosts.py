"""The pythonfmu FMUs in native (C/C++) hosts, with nothing set in the environment:
a small C host of the test suite (tests/data/native_host.c) and Ecos' command-line
program from the ecospy wheel, compared with fmpy and with our master."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.c_hosts import CASES, fmpy_values, run_host, unpacked

MODELS = ["ToraPlant", "SsgfptController"]


@pytest.fixture(scope="module")
def host(native_host) -> Path:
    return native_host


@pytest.mark.parametrize("model", MODELS)
def test_a_c_host_with_an_empty_environment_steps_each_fmu_as_fmpy_does(built, host, tmp_path, model):
    sets, gets = CASES[model]
    completed = run_host(host, built / f"{model}.fmu", tmp_path, sets, gets)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    lines = completed.stdout.splitlines()
    assert lines[0] == "version 2.0 default" and lines[-1] == "done"
    values = [float(line.split()[1]) for line in lines[1:-1] if not line.startswith("log")]
    expected = fmpy_values(built / f"{model}.fmu", sets, gets)
    assert values == expected  # bit for bit (printed with 17 significant digits)
    assert all(np.isfinite(values)) and any(v != 0.0 for v in values)


@pytest.mark.parametrize("model", MODELS)
def test_without_libpython_instantiate_returns_null_after_one_clear_message(built, host, tmp_path, model):
    missing = tmp_path / "no" / "libpython3.so"
    completed = run_host(host, built / f"{model}.fmu", tmp_path / "fmu", {}, [], env={"TORA_COSIM_LIBPYTHON": str(missing)})
    assert completed.returncode == 3, completed.stdout + completed.stderr  # a normal exit, no signal
    logs = [line for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert len(logs) == 1
    message = logs[0]
    assert message.startswith("log 3 ")  # fmi2Error
    assert str(missing) in message and "TORA_COSIM_LIBPYTHON" in message and "libpython" in message
    # Answered without loading anything, before instantiation.
    assert completed.stdout.splitlines()[0] == "version 2.0 default"
    # fmi2DoStep and fmi2FreeInstance on the NULL instance: an error status, no crash.
    assert "step 3" in completed.stdout.splitlines()


def test_the_recorded_libpython_is_the_building_interpreters(built, host, tmp_path):
    """With the variable unset the shim loads the path the build recorded; naming it
    explicitly gives the same run."""
    from fmus.toolkit.pythonfmu_compat import libpython_path

    recorded = libpython_path()
    assert recorded and Path(recorded).is_file()
    sets, gets = CASES["ToraPlant"]
    plain = run_host(host, built / "ToraPlant.fmu", tmp_path / "a", sets, gets)
    named = run_host(host, built / "ToraPlant.fmu", tmp_path / "b", sets, gets, env={"TORA_COSIM_LIBPYTHON": recorded})
    assert plain.returncode == named.returncode == 0 and plain.stdout == named.stdout


@pytest.mark.parametrize("form", ["file:///", "file:/", "file://localhost/"])
def test_the_resource_location_may_take_any_file_uri_form_and_escapes(built, host, tmp_path, form):
    """pythonfmu itself strips only a literal 'file://' and decodes only %20; the shim
    hands it the decoded path, so '#' (%23) and the other URI forms work too."""
    sets, gets = CASES["ToraPlant"]
    folder = tmp_path / "a folder #1"
    completed = run_host(host, built / "ToraPlant.fmu", folder, sets, gets,
                         uri=lambda path: form + path.as_uri().removeprefix("file:///"))
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert "%23" in completed.args[3] and "%20" in completed.args[3]
    values = [float(line.split()[1]) for line in completed.stdout.splitlines()[1:-1] if not line.startswith("log")]
    assert values == fmpy_values(built / "ToraPlant.fmu", sets, gets)


def test_a_folder_that_is_not_the_fmus_resources_gives_null_and_one_message(built, host, tmp_path):
    (tmp_path / "elsewhere").mkdir()
    completed = run_host(host, built / "ToraPlant.fmu", tmp_path / "fmu", {}, [],
                         uri=lambda path: (tmp_path / "elsewhere").as_uri())
    assert completed.returncode == 3, completed.stdout + completed.stderr
    logs = [line for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert len(logs) == 1 and "not this FMU's resources folder" in logs[0] and "elsewhere" in logs[0]


def test_pythonfmus_own_library_cannot_load_in_a_native_host(built, host, tmp_path):
    """The defect the shim is for: not linked to libpython, so without Python in the
    process its CPython symbols are undefined."""
    library, guid, resources, _ = unpacked(built / "ToraPlant.fmu", tmp_path)
    real = library.with_name("ToraPlant_pythonfmu.so")
    completed = subprocess.run([str(host), str(real), guid, resources, "1", "0.001"], env={}, capture_output=True,
                               text=True, timeout=60)
    assert completed.returncode == 2 and "undefined symbol: _Py" in completed.stderr, completed.stderr


def test_pythonfmus_own_library_crashes_on_a_resource_uri_with_an_escape(built, host, tmp_path):
    """With libpython preloaded (the old recipe) it loads, but a '%23' in the URI makes
    a folder that does not exist, and the host dies of a signal; through the shim
    the same URI works (test_the_resource_location_may_take_any_file_uri_form_and_escapes)."""
    from fmus.toolkit.pythonfmu_compat import libpython_path

    folder = tmp_path / "a folder #1"
    library, guid, resources, _ = unpacked(built / "ToraPlant.fmu", folder)
    assert "%23" in resources
    real = library.with_name("ToraPlant_pythonfmu.so")
    completed = subprocess.run([str(host), str(real), guid, resources, "1", "0.001"],
                               env={"LD_PRELOAD": libpython_path()}, capture_output=True, text=True, timeout=60)
    assert completed.returncode < 0, completed.stdout + completed.stderr


# -- Ecos' command-line program ---------------------------------------------------------------


def test_the_variable_is_ignored_in_a_python_host(built, tmp_path):
    """In a Python host the shim uses the interpreter that is there: a libpython that
    does not exist changes nothing."""
    from fmpy import simulate_fmu

    script = (
        "import sys\nfrom fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], stop_time=0.01, output_interval=0.001, start_values={'Q1': 1.0}, output=['q1'])\n"
        "print(repr(float(r['q1'][-1])))\n"
    )
    env = dict(os.environ, TORA_COSIM_LIBPYTHON=str(tmp_path / "missing.so"))
    completed = subprocess.run([sys.executable, "-c", script, str(built / "ToraPlant.fmu")], env=env,
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    here = simulate_fmu(str(built / "ToraPlant.fmu"), stop_time=0.01, output_interval=0.001, start_values={"Q1": 1.0},
                        output=["q1"])
    assert float(completed.stdout.strip()) == float(here["q1"][-1]) != 0.0
