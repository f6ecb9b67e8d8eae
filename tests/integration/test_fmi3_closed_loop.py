"""The FMI 3.0 native FMUs in the master: the all-FMI-3.0 closed loop
(out/fmi3/ToraClosedLoopNative.ssp) and both mixes of an FMI 3.0 and an FMI 2.0 FMU
give the FMI 2.0 loop's rows to the last bit, Gauss-Seidel and Jacobi, through the C
kernel and the Python loop; check accepts them; a sweep runs the FMI 3.0 system."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from orchestrator.api import simulate
from tests.helpers import require_c_kernel, spy_on_loops

STOP = 3.0
CASES = {  # name -> (system, components swapped in from out/fmi3/)
    "all FMI 3.0": ("fmi3/ToraClosedLoopNative.ssp", {}),
    "FMI 3.0 plant, FMI 2.0 controller": ("ToraClosedLoopNative.ssp", {"plant": "fmi3/ToraPlantNative.fmu"}),
    "FMI 2.0 plant, FMI 3.0 controller": ("ToraClosedLoopNative.ssp",
                                          {"controller": "fmi3/SsgfptControllerNative.fmu"}),
}
SETTINGS = {"gauss-seidel": {}, "jacobi": {"parameter_set": "jacobi"}}


def _frame(built, system: str, replace: dict, algorithm: str):
    return simulate(built / system, stop_time=STOP, algorithm=algorithm,
                    replace={name: built / path for name, path in replace.items()}, **SETTINGS[algorithm])


def _same_bits(a, b) -> bool:
    return list(a.columns) == list(b.columns) and np.array_equal(
        a.to_numpy(dtype=np.float64).view(np.int64), b.to_numpy(dtype=np.float64).view(np.int64))


def test_the_build_writes_the_fmi3_system_of_the_fmi3_pair(built):
    import zipfile

    from fmpy import read_model_description

    system = built / "fmi3" / "ToraClosedLoopNative.ssp"
    with zipfile.ZipFile(system) as archive:
        members = [name for name in archive.namelist() if name.endswith(".fmu")]
        assert sorted(members) == ["resources/SsgfptControllerNative.fmu", "resources/ToraPlantNative.fmu"]
        for name in members:
            archive.extract(name, built / "fmi3-check")
    for name in members:
        assert read_model_description(str(built / "fmi3-check" / name)).fmiVersion == "3.0"


@pytest.mark.parametrize("algorithm", SETTINGS)
@pytest.mark.parametrize("case", CASES)
def test_fmi3_and_mixed_loops_are_the_fmi2_loop_bit_for_bit(built, monkeypatch, case, algorithm):
    require_c_kernel()
    used = spy_on_loops(monkeypatch)
    system, replace = CASES[case]
    frames = []
    for label, flag in (("python", "1"), ("kernel", "0")):
        monkeypatch.setenv("ORCHESTRATOR_PURE_PYTHON", flag)
        used.clear()
        reference = _frame(built, "ToraClosedLoopNative.ssp", {}, algorithm)
        frame = _frame(built, system, replace, algorithm)
        assert set(used) == {label}
        assert _same_bits(frame, reference), f"{case}, {algorithm}, {label} loop"
        frames.append(frame)
    assert _same_bits(*frames)
    assert np.max(np.abs(frames[0]["controller.Q1"].to_numpy())) > 1.0  # a run that moves


def test_check_accepts_the_fmi3_loop_and_a_sweep_runs_it(built, tmp_path):
    cli = [sys.executable, "-m", "orchestrator.tora.cli"]
    result = tmp_path / "fmi3.csv"
    run = subprocess.run([*cli, "run", "--system", str(built / "fmi3" / "ToraClosedLoopNative.ssp"), "--stop-time", "3",
                          "--output", str(result)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    check = subprocess.run([*cli, "check", str(result), "--overlap"], capture_output=True, text=True, timeout=600)
    assert check.returncode == 0 and "check passed" in check.stdout, check.stdout[-2000:] + check.stderr[-2000:]
    sweep = subprocess.run([*cli, "sweep", "--system", str(built / "fmi3" / "ToraClosedLoopNative.ssp"), "--grid",
                            "controller.Ac1=-2,-1", "--stop-time", "1", "--workers", "1", "--out", str(tmp_path / "sw")],
                           capture_output=True, text=True, timeout=600)
    assert sweep.returncode == 0, sweep.stderr[-2000:]
    rows = (tmp_path / "sw" / "sweep.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ok," in row or row.endswith(",ok") or "ok" in row.split(",") for row in rows[1:])


def test_a_wrong_instantiation_token_is_one_line_with_the_fmus_own_reason(built, tmp_path):
    """The FMI 3.0 slave keeps the FMU's messages of a refused call as the FMI 2.0 one does."""
    import re
    import zipfile

    bad = tmp_path / "badtoken.fmu"
    with zipfile.ZipFile(built / "fmi3" / "ToraPlantNative.fmu") as source, zipfile.ZipFile(bad, "w") as copy:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb'instantiationToken="[^"]*"', b'instantiationToken="{00000000-bad}"', data)
            copy.writestr(item, data)
    run = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "run", "--system",
                          str(built / "ToraClosedLoopNative.ssp"), "--plant", str(bad), "--stop-time", "0.01",
                          "--output", str(tmp_path / "r.csv")], capture_output=True, text=True, timeout=600)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "wrong instantiation token" in lines[0] and "ToraPlantNative" in lines[0], lines
