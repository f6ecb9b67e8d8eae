"""Every FMI call of the native FMUs in every mode, FMI 2.0 and 3.0, against the
standards' state machines (FMI 2.0.4 sections 3.2.3 and 4.2.4; FMI 3.0 sections 3.2
and 4.2), each call in a child process of a C host (tests/data/mode_host_fmi2.c,
mode_host_fmi3.c), so that a crash is a failing case: an allowed call succeeds
without a log line, a forbidden one returns an error with exactly one log line and
never crashes.  fmi2Reset and fmi3Reset restore every start value.

STANDARD and STANDARD3 (tests/fmi_standard.py) are the standards' tables, written from the specifications; the glue's
own table (FMI2_CALLS, FMI3_CALLS in fmus/toolkit/native/fmi*_functions.c) must equal it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fmus.build import NATIVE_MODELS, build_model
from fmus.toolkit.native_build import COMMON_FOLDER, find_compiler, fmpy_include_dir
from tests.fmi_standard import STANDARD, STANDARD3
from tests.helpers import c_compiler
from tests.paths import DATA

# They build native FMUs: the integration tier (see tests/conftest.py).
pytestmark = [pytest.mark.skipif(c_compiler() is None, reason="no C compiler to build the native FMUs"),
              pytest.mark.integration, pytest.mark.fmu_build]

TABLES = {"2.0": STANDARD, "3.0": STANDARD3}
GLUE_FILES = {"2.0": ("fmi2_functions.c", "FMI2_CALLS"), "3.0": ("fmi3_functions.c", "FMI3_CALLS")}
#: The modes the host reaches, per interface (no call of Model Exchange ends in error mode).
REACHED = {"cs": ["instantiated", "initialization", "step", "terminated", "error"],
           "me": ["instantiated", "initialization", "event", "continuous", "terminated"]}
#: (FMU, interface) pairs: the plant offers both, the controller co-simulation only.
INSTANCES = [("ToraPlantNative", "cs"), ("ToraPlantNative", "me"), ("SsgfptControllerNative", "cs"),
             ("ToraSensorNative", "cs")]
_TOKENS = {"INS": "instantiated", "INI": "initialization", "STP": "step", "TRM": "terminated", "ERR": "error",
           "EVT": "event", "CTS": "continuous"}


def glue_table(version: str) -> dict[str, tuple[set[str], set[str]]]:
    """FMIn_CALLS of the version's glue, as STANDARD spells it (its mode macros, and the
    glue section's of model.h, expanded)."""
    file, macro = GLUE_FILES[version]
    source = (COMMON_FOLDER / "model.h").read_text() + (COMMON_FOLDER / file).read_text()
    composites = dict(re.findall(r"#define (ANY|GET|SET_CONTINUOUS|SET_DISCRETE) \(([^)]*)\)", source))

    def modes_of(token: str) -> set[str]:
        token = token.strip()
        if token == "NONE":
            return set()
        if token in composites:
            return set().union(*(modes_of(t) for t in composites[token].split("|")))
        return {_TOKENS[token]}

    block = re.search(rf"#define {macro}\(X\)((?:[^\n]*\\\n)*[^\n]*)", source).group(1)
    table = {}
    for name, modes, interfaces in re.findall(r"X\((\w+), ([^,]+), ([^)]+)\)", block):
        table[name] = (set().union(*(modes_of(t) for t in modes.split("|"))),
                       {t.strip().lower() for t in interfaces.split("|")})
    return table


@pytest.mark.parametrize("version", TABLES)
def test_the_glue_has_the_standards_table(version):
    assert glue_table(version) == TABLES[version]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[tuple[str, str], Path]:
    """(FMI version, model) -> FMU."""
    built = {}
    for version in TABLES:
        out = tmp_path_factory.mktemp(f"native{version[0]}")
        for model in NATIVE_MODELS:
            built[version, model] = build_model(model, out, version=version, references=False)
    return built


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("mode_host")
    binaries = {}
    for version in TABLES:
        binary = folder / f"mode_host_fmi{version[0]}"
        command = [*find_compiler(None), "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror",
                   f"-I{fmpy_include_dir()}", str(DATA / f"{binary.name}.c"), "-o", str(binary), "-ldl"]
        completed = subprocess.run(command, capture_output=True, text=True)
        assert completed.returncode == 0, completed.stderr
        binaries[version] = binary
    return binaries


@pytest.mark.parametrize("version", TABLES)
def test_the_host_makes_every_call_of_the_table(hosts, version):
    listed = subprocess.run([str(hosts[version]), "--calls"], capture_output=True, text=True, check=True).stdout
    assert sorted(listed.split()) == sorted(TABLES[version])


@pytest.fixture(scope="module")
def results(fmus, hosts, tmp_path_factory) -> dict[tuple[str, str, str], dict[tuple[str, str], list[str]]]:
    """(version, model, interface) -> (call, mode) -> the host's words for that case."""
    found = {}
    for (version, model), fmu in fmus.items():
        folder = Path(extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(model))))
        description = read_model_description(str(fmu))
        token = description.guid if version == "2.0" else description.instantiationToken
        platform = "linux64" if version == "2.0" else "x86_64-linux"
        inputs = [str(v.valueReference) for v in description.modelVariables
                  if v.causality == "input" and v.type in ("Real", "Float64")]
        for interface in [i for m, i in INSTANCES if m == model]:
            n_states = len(description.derivatives) if interface == "me" else 0
            completed = subprocess.run(
                [str(hosts[version]), str(folder / "binaries" / platform / f"{model}.so"), token, interface,
                 str(n_states), *inputs], capture_output=True, text=True, timeout=300,
            )
            assert completed.returncode == 0, completed.stderr
            rows = [line.split(" ", 4) for line in completed.stdout.splitlines()]
            found[version, model, interface] = {(row[0], row[1]): row[2:] for row in rows}
    return found


CASES = [(version, model, interface, call, mode) for version, table in TABLES.items()
         for model, interface in INSTANCES for call in table for mode in REACHED[interface]]


@pytest.mark.parametrize("version, model, interface, call, mode", CASES,
                         ids=[f"fmi{v[0]}-{m}-{i}-{c}-{mode}" for v, m, i, c, mode in CASES])
def test_every_call_in_every_mode(results, version, model, interface, call, mode):
    function = f"fmi{version[0]}{call}"
    row = results[version, model, interface][call, mode]
    assert row[0] not in ("crash", "exit"), f"{function} in {mode}: {' '.join(row)}"
    status, lines = int(row[0]), int(row[1])
    message = row[2] if len(row) > 2 else ""
    modes, interfaces = TABLES[version][call]
    if mode in modes and interface in interfaces:
        assert status in (0, 1, 2) and lines == 0, f"{function} in {mode}: status {status}, {message!r}"
    else:
        assert status == 3 and lines == 1, f"{function} in {mode}: status {status}, {lines} log lines"
        assert f"{function} must not be called in" in message


def _changed(variable) -> object:
    """A value other than the start value, of the variable's type."""
    if variable.type == "Boolean":
        return variable.start not in ("true", "1", True)
    if variable.type in ("Integer", "Int32"):
        return int(variable.start or 0) + 2
    start = float(variable.start or 0.0)
    return start * 1.4 if start else 0.25


@pytest.mark.parametrize("version", TABLES)
@pytest.mark.parametrize("model", ["ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative"])
def test_reset_restores_every_start_value(fmus, tmp_path, model, version):
    description = read_model_description(str(fmus[version, model]))
    folder = extract(str(fmus[version, model]), unzipdir=str(tmp_path))
    if version == "2.0":
        fmu = FMU2Slave(guid=description.guid, unzipDirectory=folder, modelIdentifier=model, instanceName="reset")
        access = {"Real": (fmu.getReal, fmu.setReal), "Integer": (fmu.getInteger, fmu.setInteger),
                  "Boolean": (fmu.getBoolean, fmu.setBoolean)}
    else:
        fmu = FMU3Slave(guid=description.instantiationToken, unzipDirectory=folder, modelIdentifier=model,
                        instanceName="reset")
        access = {"Float64": (fmu.getFloat64, fmu.setFloat64), "Int32": (fmu.getInt32, fmu.setInt32),
                  "Boolean": (fmu.getBoolean, fmu.setBoolean)}
    variables = [v for v in description.modelVariables if v.causality != "independent"]
    settable = [v for v in variables if v.causality in ("parameter", "input")]

    def read(selection) -> dict[str, object]:
        return {v.name: access[v.type][0]([v.valueReference])[0] for v in selection}

    def initialize() -> None:
        if version == "2.0":
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        else:
            fmu.enterInitializationMode(startTime=0.0)

    fmu.instantiate()
    initialize()
    fresh = read(variables)
    altered = {v.name: _changed(v) for v in settable}
    for v in settable:
        access[v.type][1]([v.valueReference], [altered[v.name]])
    assert read(settable) == altered  # e.g. M = 7.0 reads 7.0
    try:  # the altered set may be refused; the reset must undo it either way
        fmu.exitInitializationMode()
        for k in range(3):
            fmu.doStep(k * 0.001, 0.001)
    except FMICallException:
        pass
    fmu.reset()
    initialize()
    assert read(variables) == fresh
    assert read(settable) == {v.name: _typed_start(v) for v in settable}
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.001)
    fmu.terminate()
    fmu.freeInstance()


def _typed_start(variable) -> object:
    if variable.type == "Boolean":
        return variable.start in ("true", "1", True)
    if variable.type in ("Integer", "Int32"):
        return int(variable.start)
    return float(variable.start)


def test_the_log_categories_of_the_binary_are_those_of_the_model_descriptions():
    from fmus.toolkit.model_structure import LOG_CATEGORIES

    source = (COMMON_FOLDER / "instance.c").read_text()
    block = re.search(r"LOG_CATEGORIES\[\] = \{([^}]*)\}", source).group(1)
    assert re.findall(r'"(\w+)"', block) == list(LOG_CATEGORIES)
