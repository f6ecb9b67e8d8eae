"""Inputs that stay inside their archives and within range: a system or FMU reads only
from inside itself, archives have size limits, values are checked before they reach
an FMU, damaged binaries are refused before they are loaded.  (Member names and integer
parsing on their own: tests/unit/test_archive_members.py.)"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from orchestrator.ssp import BoundValue, ComponentSpec, SystemSpec, write_ssp
from tests.cli_runs import cli as _cli
from tests.cli_runs import one_line_exit_2 as _one_line_exit_2

CLI = [sys.executable, "-m", "orchestrator.tora.cli"]


def _replacing(entry: str, old: str, new: str):
    """An edit for _rewritten: in ``entry``, ``old`` becomes ``new``."""
    def edit(name: str, data: bytes) -> bytes:
        return data.replace(old.encode(), new.encode()) if name == entry else data
    return edit


def _rewritten(source: Path, target: Path, rename=None, edit=None, extra=()) -> Path:
    """A copy of a zip archive with entries renamed/edited and extra entries added."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            name = (rename or {}).get(item.filename, item.filename)
            if edit is not None:
                data = edit(item.filename, data)
            dst.writestr(name, data)
        for name, data in extra:
            dst.writestr(name, data)
    return target


def _run(system: Path, tmp_path: Path, capsys, *more: str) -> tuple[int, str]:
    return _cli(["run", "--system", str(system), "--stop-time", "0.01", "--output", str(tmp_path / "r.csv"), *more],
                capsys)


# -- 2. files from inside the archive only ------------------------------------------------------

@pytest.mark.parametrize("source, reason", [
    ("{tmp_path}/ToraPlant.fmu", "is an absolute path"),
    ("../ToraPlant.fmu", "leads out of the archive"),
    ("resources/../../ToraPlant.fmu", "leads out of the archive"),
    ("C:/ToraPlant.fmu", "drive letter"),
    ("resources\\ToraPlant.fmu", "backslash"),
    ("file:resources/ToraPlant.fmu", "URI scheme"),
])
def test_a_component_source_outside_the_archive_is_refused(system_file, tmp_path, capsys, source, reason):
    """Even when the archive holds an entry of that very name (the host file must not be read)."""
    source = source.format(tmp_path=tmp_path.as_posix())
    if source.startswith("/"):
        Path(source).write_bytes(b"not read")  # the host file it would have loaded
    plant = zipfile.ZipFile(system_file).read("resources/ToraPlant.fmu")
    edit = _replacing("SystemStructure.ssd", 'source="resources/ToraPlant.fmu"', f'source="{source}"')
    bad = _rewritten(system_file, tmp_path / "bad.ssp", edit=edit, extra=[(source, plant)])
    code, err = _run(bad, tmp_path, capsys)
    _one_line_exit_2(code, err, str(bad), reason, "only paths inside the archive")


@pytest.mark.parametrize("identifier", ["../ToraPlant", "binaries/ToraPlant", "..\\ToraPlant", "C:ToraPlant"])
def test_a_model_identifier_that_is_not_a_file_name_is_refused(built, tmp_path, capsys, system_file, identifier):
    edit = _replacing("modelDescription.xml", 'modelIdentifier="ToraPlant"', f'modelIdentifier="{identifier}"')
    fmu = _rewritten(built / "ToraPlant.fmu", tmp_path / "evil.fmu", edit=edit)
    code, err = _run(system_file, tmp_path, capsys, "--plant", str(fmu))
    _one_line_exit_2(code, err, "modelIdentifier", "is not a plain file name")


@pytest.mark.parametrize("entry", ["/etc/evil.txt", "C:/evil.txt", "resources\\evil.txt", "../evil.txt", "a:b"])
def test_an_fmu_entry_outside_the_archive_is_refused(built, tmp_path, capsys, system_file, entry):
    fmu = _rewritten(built / "ToraPlant.fmu", tmp_path / "entries.fmu", extra=[(entry, b"x")])
    code, err = _run(system_file, tmp_path, capsys, "--plant", str(fmu))
    _one_line_exit_2(code, err, "only paths inside the archive")


def test_archive_size_limits_are_checked_before_reading(system_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ORCHESTRATOR_MAX_XML_BYTES", "1000")
    code, err = _run(system_file, tmp_path, capsys)
    _one_line_exit_2(code, err, "SystemStructure.ssd inflates to more than 1000 bytes", "ORCHESTRATOR_MAX_XML_BYTES")
    monkeypatch.delenv("ORCHESTRATOR_MAX_XML_BYTES")
    monkeypatch.setenv("ORCHESTRATOR_MAX_FMU_BYTES", "100000")
    code, err = _run(system_file, tmp_path, capsys)
    _one_line_exit_2(code, err, "inflates to more than 100000 bytes", "ORCHESTRATOR_MAX_FMU_BYTES")
    monkeypatch.setenv("ORCHESTRATOR_MAX_FMU_BYTES", "lots")
    code, err = _run(system_file, tmp_path, capsys)
    _one_line_exit_2(code, err, "ORCHESTRATOR_MAX_FMU_BYTES='lots': expected a number of bytes")


def test_a_zip_bomb_ssd_is_refused_without_inflating_it(system_file, tmp_path):
    """A 0.5 GB SystemStructure.ssd (500 kB compressed): refused at the default limit
    while the process stays small."""
    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(system_file) as src, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename != "SystemStructure.ssd":
                dst.writestr(item, src.read(item))
        with dst.open("SystemStructure.ssd", "w") as stream:
            block = b" " * (1 << 20)
            for _ in range(512):
                stream.write(block)
    # VmHWM is the peak of this process's own memory map; getrusage's ru_maxrss would
    # also count the parent's peak, which Linux carries over fork and exec.
    probe = ("import sys\nfrom orchestrator.tora.cli import main\ncode = main(sys.argv[1:])\n"
             "peak = next(int(line.split()[1]) for line in open('/proc/self/status') if line.startswith('VmHWM:'))\n"
             "print(peak // 1024, code)")
    completed = subprocess.run([sys.executable, "-c", probe, "run", "--system", str(bomb), "--output",
                                str(tmp_path / "r.csv")], capture_output=True, text=True, timeout=120)
    peak_mb, code = map(int, completed.stdout.split())
    assert code == 2 and "inflates to more than 67108864 bytes" in completed.stderr
    assert peak_mb < 300, peak_mb


# -- 3. values checked before they reach an FMU --------------------------------------------------

@pytest.mark.parametrize("value", ["4294967297", "4294967296", "2147483648", "-2147483649", "1e10", "inf", "nan"])
def test_integers_outside_32_bits_are_refused(system_file, tmp_path, capsys, value):
    code, err = _run(system_file, tmp_path, capsys, "--set", f"controller.response_delay={value}")
    _one_line_exit_2(code, err, "controller.response_delay")
    assert "32-bit" in err or "not an Integer" in err


@pytest.mark.parametrize("ssp_type, text", [("String", "2.0"), ("Integer", "2"), ("Boolean", "true")])
def test_an_ssp_binding_of_the_wrong_type_is_refused(built, tmp_path, capsys, ssp_type, text):
    system = write_ssp(tmp_path / "typed.ssp", SystemSpec(
        "Typed", [ComponentSpec("plant", built / "ToraPlant.fmu", {"m": BoundValue(text, ssp_type)})], [],
        step_size=0.001))
    code, err = _run(system, tmp_path, capsys)
    _one_line_exit_2(code, err, f"plant.m: the system file binds an ssv:{ssp_type} value", "Real variable")


def test_an_ssp_binding_of_the_right_type_is_taken(built, tmp_path, capsys):
    system = write_ssp(tmp_path / "typed.ssp", SystemSpec(
        "Typed", [ComponentSpec("plant", built / "ToraPlant.fmu", {"m": BoundValue("2.5", "Real")})], [],
        step_size=0.001))
    code, err = _run(system, tmp_path, capsys)
    assert code == 0, err


@pytest.mark.parametrize("step, message", [("0", "must be a positive number"), ("-0.001", "must be a positive"),
                                           ("abc", "is not a finite number"), ("nan", "is not a finite number")])
def test_a_base_step_that_is_not_positive_is_refused(system_file, tmp_path, capsys, step, message):
    edit = _replacing("SystemStructure.ssd", 'baseStepSize="0.001"', f'baseStepSize="{step}"')
    bad = _rewritten(system_file, tmp_path / "step.ssp", edit=edit)
    code, err = _run(bad, tmp_path, capsys)
    _one_line_exit_2(code, err, f"baseStepSize={step!r}", message)


# -- 5. damaged binaries refused before they are loaded --------------------------------------------

def _run_in_child(arguments: list[str], env: dict | None = None) -> subprocess.CompletedProcess:
    """In a child process: a regression would be a SIGBUS, not a failed assertion here."""
    return subprocess.run([*CLI, *arguments], capture_output=True, text=True, timeout=120,
                          env=os.environ | (env or {}))


def _damaged_binary(built: Path, target: Path, damage) -> Path:
    binary = "binaries/linux64/ToraPlant.so"
    return _rewritten(built / "ToraPlant.fmu", target,
                      edit=lambda name, data: damage(data) if name == binary else data)


def _other_machine(data: bytes) -> bytes:
    return data[:18] + struct.pack("<H", 183) + data[20:]  # e_machine: AArch64


@pytest.mark.parametrize("case, damage, message", [
    ("truncated", lambda data: data[: len(data) // 2], "truncated ("),
    ("headers only", lambda data: data[:64], "truncated ("),
    ("not ELF", lambda data: b"MZ" + data[2:], "not a shared library"),
    ("other machine", _other_machine, "built for AArch64 (64-bit), this is x86-64 (64-bit)"),
])
def test_a_damaged_fmu_binary_is_refused_before_loading(built, system_file, tmp_path, case, damage, message):
    fmu = _damaged_binary(built, tmp_path / f"{case.replace(' ', '_')}.fmu", damage)
    completed = _run_in_child(["run", "--system", str(system_file), "--plant", str(fmu), "--stop-time", "0.01",
                               "--output", str(tmp_path / "r.csv")])
    assert completed.returncode == 2, completed.stderr
    err = completed.stderr.strip()
    assert len(err.splitlines()) == 1 and message in err and "binaries/linux64/ToraPlant.so" in err, err


KERNEL_PROBE = """
import logging, sys
logging.basicConfig(level=logging.WARNING)
from orchestrator import stepper
library = stepper.library()
print("loaded" if library is not None else "none")
"""


def test_a_damaged_cached_kernel_is_rebuilt_not_loaded(tmp_path):
    env = {"XDG_CACHE_HOME": str(tmp_path)}
    first = subprocess.run([sys.executable, "-c", KERNEL_PROBE], capture_output=True, text=True, timeout=180,
                           env=os.environ | env)
    assert first.stdout.strip() == "loaded", first.stderr
    [library] = (tmp_path / "orchestrator").glob("stepper-*.so")
    good = library.read_bytes()
    library.write_bytes(good[: len(good) // 3])  # a truncated cache entry: SIGBUS if it were loaded
    second = subprocess.run([sys.executable, "-c", KERNEL_PROBE], capture_output=True, text=True, timeout=180,
                            env=os.environ | env)
    assert second.returncode == 0 and second.stdout.strip() == "loaded", second.stderr
    assert "is damaged or unverified; rebuilding it" in second.stderr
    assert library.read_bytes() == good or len(library.read_bytes()) > len(good) // 2
