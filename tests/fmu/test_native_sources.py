"""An FMU's sources/ rebuild it alone: ``fmpy compile`` of a native FMU whose binaries
were removed gives a binary that checks the real GUID / instantiation token
(sources/model_guid.h) and reproduces the FMU's reference sets to the last bit, for
FMI 2.0 (SourceFiles of the model description) and 3.0 (sources/buildDescription.xml)."""

from __future__ import annotations

import functools
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.util import read_csv

from fmus.build import FMU_FOLDER, NATIVE_MODELS, build_model
from orchestrator.tora.references import (
    OPEN_LOOP_MODE,
    OPEN_LOOP_MODELS,
    OPEN_LOOP_SCENARIO,
    OPEN_LOOP_START,
    SENSOR_PARAMETERS,
)
from tests.helpers import c_compiler

pytestmark = [pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs"),
              pytest.mark.integration, pytest.mark.fmu_build]
BUILDERS = {model: functools.partial(build_model, model, references=False) for model in NATIVE_MODELS}
#: The sensor's sets are made with every stage on (orchestrator/tora/references.py).
SENSOR_START = {name: int(value) if value.isdigit() else float(value) for name, value in SENSOR_PARAMETERS}
CASES = [(version, model) for version in ("2.0", "3.0") for model in BUILDERS]


@pytest.fixture(scope="module", params=CASES, ids=[f"fmi{v[0]}-{m}" for v, m in CASES])
def rebuilt(request, tmp_path_factory) -> tuple[str, str, Path]:
    """(version, model, the FMU rebuilt by fmpy compile from its sources alone)."""
    version, model = request.param
    folder = tmp_path_factory.mktemp(f"sources{version[0]}{model}")
    built = BUILDERS[model](folder / "built", version=version)
    stripped = folder / f"{model}.fmu"
    with zipfile.ZipFile(built) as source, zipfile.ZipFile(stripped, "w", zipfile.ZIP_DEFLATED) as sink:
        for item in source.infolist():
            if not item.filename.startswith("binaries/"):
                sink.writestr(item, source.read(item))
    completed = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(stripped)], capture_output=True,
                               text=True, timeout=600)
    assert completed.returncode == 0, completed.stdout[-2000:] + completed.stderr[-2000:]
    names = zipfile.ZipFile(stripped).namelist()
    assert any(name.startswith("binaries/") and name.endswith(f"{model}.so") for name in names), names
    return version, model, stripped


def test_the_sources_carry_the_real_guid(rebuilt):
    version, model, fmu = rebuilt
    description = read_model_description(str(fmu))
    token = description.guid if version == "2.0" else description.instantiationToken
    header = zipfile.ZipFile(fmu).read("sources/model_guid.h").decode()
    assert f'#define MODEL_GUID "{token}"' in header


def test_the_rebuilt_binary_checks_the_guid(rebuilt, tmp_path):
    version, model, fmu = rebuilt
    folder = extract(str(fmu), unzipdir=str(tmp_path))
    messages = []
    if version == "2.0":
        slave = FMU2Slave(guid="not-the-guid", unzipDirectory=folder, modelIdentifier=model, instanceName="x")
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text: messages.append(text))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(callbacks=callbacks, loggingOn=True)
    else:
        slave = FMU3Slave(guid="{not-the-token}", unzipDirectory=folder, modelIdentifier=model, instanceName="x")
        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, text: messages.append(text))
    assert any(b"wrong" in m for m in messages if isinstance(m, bytes)), messages


def test_the_rebuilt_fmu_reproduces_its_reference_sets_to_the_last_bit(rebuilt):
    version, model, fmu = rebuilt
    root = FMU_FOLDER / model / "references"
    folders = [root / "independent" / mode for mode in ("adaptive", "non_adaptive")]  # one scenario, both modes
    if model in OPEN_LOOP_MODELS:
        folders.append(root / OPEN_LOOP_SCENARIO / OPEN_LOOP_MODE)  # the plant's open-loop set too
    for folder in folders:
        reference = read_csv(str(folder / f"{model}_ref.csv"))
        inputs = folder / f"{model}_in.csv"
        start = {"adaptive": False} if folder.name == "non_adaptive" and model == "SsgfptControllerNative" else {}
        if folder.name == OPEN_LOOP_MODE:
            start = {name: float(value) for name, value in OPEN_LOOP_START.items()}
        elif model == "ToraSensorNative":
            start = SENSOR_START
        result = simulate_fmu(str(fmu), stop_time=float(reference["time"][-1]), output_interval=0.001,
                              input=read_csv(str(inputs)) if inputs.exists() else None, start_values=start,
                              output=list(reference.dtype.names[1:]))
        for name in reference.dtype.names:
            assert np.array_equal(result[name].astype(float), reference[name].astype(float)), (folder, name)
