"""fmus/toolkit/pythonfmu_compat.py: each workaround is applied to the built FMUs, a pythonfmu
other than 0.7.0 is refused in one line, and where it shows deterministically the
unpatched behaviour is what the docstrings say."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from fmus.build import recipe_module
from fmus.toolkit import pythonfmu_compat as compat
from tests.helpers import pythonfmu_build
from tests.paths import DATA, ROOT

MODELS = ("ToraPlant", "SsgfptController")


def shipped_library() -> bytes:
    import pythonfmu

    return (Path(pythonfmu.__file__).parent / compat.LINUX_LIBRARY).read_bytes()


def archive_entries(fmu: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


# -- what the build applies -------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
def test_the_fmu_carries_the_shim_and_pythonfmus_library_with_the_exit_hook_disarmed(built, model):
    entries = archive_entries(built / f"{model}.fmu")
    binaries = sorted(name for name in entries if name.startswith("binaries/"))
    assert binaries == [f"binaries/linux64/{model}.so", f"binaries/linux64/{model}_pythonfmu.so"]  # no win64
    original = shipped_library()
    assert hashlib.sha256(original).hexdigest() == compat.LINUX_LIBRARY_SHA256
    real = entries[f"binaries/linux64/{model}_pythonfmu.so"]
    hook, _ = compat.dynamic_symbol(original, compat.EXIT_HOOK)
    assert len(real) == len(original)
    assert [i for i, (a, b) in enumerate(zip(original, real)) if a != b] == [hook] and real[hook] == compat.RET
    shim = entries[f"binaries/linux64/{model}.so"]
    assert compat.dynamic_symbol(shim, compat.EXIT_HOOK) is None  # ours, not pythonfmu's
    exported = [b"fmi2" + name for name in (
        b"GetTypesPlatform", b"GetVersion", b"SetDebugLogging", b"Instantiate", b"FreeInstance", b"SetupExperiment",
        b"EnterInitializationMode", b"ExitInitializationMode", b"Terminate", b"Reset", b"GetReal", b"GetInteger",
        b"GetBoolean", b"GetString", b"SetReal", b"SetInteger", b"SetBoolean", b"SetString", b"GetFMUstate",
        b"SetFMUstate", b"FreeFMUstate", b"SerializedFMUstateSize", b"SerializeFMUstate", b"DeSerializeFMUstate",
        b"GetDirectionalDerivative", b"SetRealInputDerivatives", b"GetRealOutputDerivatives", b"DoStep",
        b"CancelStep", b"GetStatus", b"GetRealStatus", b"GetIntegerStatus", b"GetBooleanStatus", b"GetStringStatus",
    )]
    assert all(compat.dynamic_symbol(original, name) is not None for name in exported)  # the whole CS API
    assert [name for name in exported if compat.dynamic_symbol(shim, name) is None] == []


@pytest.mark.parametrize("model", MODELS)
def test_pythonfmu_is_inside_under_a_private_name_and_the_entry_script_balances_references(built, model):
    recipe = recipe_module(model).recipe()
    entries = archive_entries(built / f"{model}.fmu")
    assert f"resources/{recipe.prefix}_pythonfmu/__init__.py" in entries
    assert not any(name.startswith("resources/pythonfmu/") for name in entries)
    script = entries[f"resources/{recipe.entry_name}.py"].decode()
    assert script == compat.ENTRY_SCRIPT.format(model=model, module=recipe.slave_module.stem)
    assert entries["resources/slavemodule.txt"].decode().strip() == recipe.entry_name


def test_initial_unknowns_are_what_plain_pythonfmu_leaves_out(built, tmp_path):
    raw = pythonfmu_build(DATA / "faulty_slave.py", tmp_path)
    problems = validate_fmu(str(raw))
    assert len(problems) == 1 and "InitialUnknowns" in problems[0]  # the upstream defect
    from xml.etree import ElementTree

    completed = ElementTree.fromstring(compat.complete_model_structure(archive_entries(raw)["modelDescription.xml"]))
    assert [u.get("index") for u in completed.find("ModelStructure/InitialUnknowns")] == ["3"]  # y
    for model in MODELS:
        root = ElementTree.fromstring(archive_entries(built / f"{model}.fmu")["modelDescription.xml"])
        outputs = {u.get("index") for u in root.find("ModelStructure/Outputs")}
        assert outputs <= {u.get("index") for u in root.find("ModelStructure/InitialUnknowns")}


# -- refusals ------------------------------------------------------------------------------------


def one_line_build(tmp_path: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    completed = subprocess.run(
        [sys.executable, "-m", "orchestrator.tora.cli", "build", "--out", str(tmp_path / "out")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )
    assert completed.returncode == 2, completed.stdout + completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tora-cosim: error: "), completed.stderr
    assert not (tmp_path / "out" / "ToraPlant.fmu").exists()
    return completed


def test_build_refuses_another_pythonfmu_release_in_one_line(tmp_path):
    """A pythonfmu 0.7.1 (a stand-in package first on the path, with a library of other bytes)."""
    fake = tmp_path / "site" / "pythonfmu"
    (fake / compat.LINUX_LIBRARY).parent.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "0.7.1"\n')
    (fake / compat.LINUX_LIBRARY).write_bytes(b"\x7fELF another build")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(fake.parent), str(ROOT)]))
    line = one_line_build(tmp_path, env).stderr
    assert "pythonfmu 0.7.1 is installed" in line and f"supports pythonfmu {compat.SUPPORTED_VERSION}" in line


def test_a_different_library_under_the_same_version_is_refused_in_one_line():
    with pytest.raises(compat.PythonfmuMismatch) as caught:
        compat.check_library(shipped_library() + b"\0", compat.SUPPORTED_VERSION)
    message = str(caught.value)
    assert "\n" not in message and f"pythonfmu {compat.SUPPORTED_VERSION}" in message and "SHA-256" in message


def test_the_exit_hook_patch_raises_where_there_is_no_hook(built):
    shim = archive_entries(built / "ToraPlant.fmu")["binaries/linux64/ToraPlant.so"]
    with pytest.raises(compat.FmuBuildError, match="finalizePythonInterpreter"):
        compat.disarm_exit_hook(shim)


def test_without_a_c_compiler_the_build_stops_with_one_line(tmp_path):
    env = dict(os.environ, CC=str(tmp_path / "no-such-cc"))
    line = one_line_build(tmp_path, env).stderr
    assert "ToraPlant.fmu needs a C compiler for its loader shim" in line and "no-such-cc" in line


# -- the shim against pythonfmu's own library -------------------------------------------------------

CALLS = r"""
import ctypes, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

path, mode = sys.argv[1], int(sys.argv[2])
description = read_model_description(path)
fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(path),
                modelIdentifier=description.coSimulation.modelIdentifier, instanceName="faulty")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
vr = {v.name: v.valueReference for v in description.modelVariables}
fmu.setInteger([vr["mode"]], [mode])
fmu.enterInitializationMode()
fmu.exitInitializationMode()
library = fmu.dll
library.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
library.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
library.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
for k in range(1000):
    status = library.fmi2DoStep(fmu.component, k * 0.001, 0.001, 1)
    if status:
        break
value = (ctypes.c_double * 1)()
after = library.fmi2GetReal(fmu.component, (ctypes.c_uint * 1)(vr["y"]), 1, value)
library.fmi2FreeInstance(fmu.component)
print(k, status, after)
"""


@pytest.fixture(scope="module")
def faulty(tmp_path_factory) -> dict[str, Path]:
    """The faulty slave as plain pythonfmu builds it (exit hook disarmed, so the process
    exits cleanly) and with our loader shim in front."""
    folder = tmp_path_factory.mktemp("faulty")
    raw = pythonfmu_build(DATA / "faulty_slave.py", folder)
    variants = {"plain": folder / "plain.fmu", "shim": folder / "shim.fmu"}
    for variant, target in variants.items():
        with zipfile.ZipFile(raw) as source, zipfile.ZipFile(target, "w") as sink:
            for name in source.namelist():
                data = source.read(name)
                if name == "binaries/linux64/Faulty.so":
                    if variant == "plain":
                        sink.writestr(name, compat.disarm_exit_hook(data))
                    else:
                        guid = compat.model_guid(source.read("modelDescription.xml"))
                        for entry, binary in compat.platform_binaries(name, data, "Faulty", guid).items():
                            sink.writestr(entry, binary)
                elif not name.startswith("binaries/"):
                    sink.writestr(name, data)
    return variants


def calls(fmu: Path, mode: int) -> tuple[int, int, int]:
    """(step index of the failure, fmi2DoStep's status, a following fmi2GetReal's status)."""
    completed = subprocess.run([sys.executable, "-c", CALLS, str(fmu), str(mode)], capture_output=True, text=True,
                               timeout=120, env=dict(os.environ, TORA_COSIM_FMU_STDERR="0"))
    assert completed.returncode == 0, completed.stderr
    return tuple(int(x) for x in completed.stdout.split()[-3:])


def test_a_failed_step_is_fmi2discard_from_pythonfmu_and_fmi2error_through_the_shim(faulty):
    assert calls(faulty["plain"], 1) == (500, 2, 0)  # fmi2Discard: "retry with a smaller step"
    assert calls(faulty["shim"], 1) == (500, 3, 0)  # fmi2Error


def test_after_fmi2fatal_pythonfmu_answers_calls_and_the_shim_does_not(faulty):
    """FMI 2.0 allows no call after fmi2Fatal; pythonfmu, having released the slave's
    objects, still answers fmi2OK; the shim answers fmi2Fatal and the free is skipped."""
    assert calls(faulty["plain"], 2) == (500, 4, 0)
    assert calls(faulty["shim"], 2) == (500, 4, 4)


def test_a_python_without_shared_libpython_records_none_and_the_shim_says_so(native_host, built, tmp_path, monkeypatch):
    """A statically linked Python: the build warns, and in a native host the shim's one
    message asks for the variable instead of loading something else."""
    real_config = compat.sysconfig.get_config_var
    monkeypatch.setattr(compat.sysconfig, "get_config_var",
                        lambda name: 0 if name == "Py_ENABLE_SHARED" else real_config(name))
    assert compat.libpython_path() == ""
    with pytest.warns(UserWarning, match="no shared libpython"):
        shim = compat.loader_shim("ToraPlant", "guid")
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(built / "ToraPlant.fmu") as archive:
        archive.extractall(folder)
    (folder / "binaries/linux64/ToraPlant.so").write_bytes(shim)
    completed = subprocess.run([str(native_host), str(folder / "binaries/linux64/ToraPlant.so"), "guid",
                                (folder / "resources").as_uri(), "1", "0.001"], env={}, capture_output=True,
                               text=True, timeout=60)
    assert completed.returncode == 3, completed.stdout + completed.stderr
    logs = [line for line in completed.stdout.splitlines() if line.startswith("log ")]
    assert len(logs) == 1 and "set TORA_COSIM_LIBPYTHON" in logs[0] and "none to record" in logs[0]
