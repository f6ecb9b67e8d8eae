"""The generic core is a master a second application could import: it never names this
application (TORA, tora-cosim), reads only its own and standard environment variables,
and keeps its FMI-version words out of the master."""

from __future__ import annotations

import ast
import os
import re
from pathlib import Path

import pytest

from orchestrator import environment
from orchestrator.tora import renamed_environment
from tests.paths import ROOT

CORE = ROOT / "orchestrator"
#: The package's two doors: its docstring says where the application lives, and
#: orchestrator.api is the application's Python API, kept at that path for its users.
DOORS = {"__init__.py", "api.py"}
#: Variables every C or Python tool reads; anything else the core reads is its own.
STANDARD_VARIABLES = {"CC", "TMPDIR", "XDG_CACHE_HOME"}


def core_files() -> list[Path]:
    files = [*CORE.glob("*.py"), *CORE.glob("*.c"), *CORE.glob("*.h")]
    return sorted(path for path in files if path.name not in DOORS)


def names_the_application(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if re.search(r"tora", line, re.IGNORECASE)]


def environment_names(tree: ast.AST) -> set[str]:
    """String literals read from os.environ (get, [], getenv) and the *_VARIABLE constants."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.args:
            target = ast.unparse(node.func.value)
            if (target == "os.environ" and node.func.attr in ("get", "pop")) or ast.unparse(node.func) == "os.getenv":
                if isinstance(node.args[0], ast.Constant):
                    found.add(node.args[0].value)
        if isinstance(node, ast.Subscript) and ast.unparse(node.value) == "os.environ":
            if isinstance(node.slice, ast.Constant):
                found.add(node.slice.value)
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            if any(isinstance(t, ast.Name) and t.id.endswith("_VARIABLE") for t in node.targets):
                found.add(node.value.value)
    return found


def test_the_core_is_not_empty():
    assert len(core_files()) >= 20 and any(p.suffix == ".c" for p in core_files())


@pytest.mark.parametrize("path", core_files(), ids=lambda p: p.name)
def test_no_core_file_names_the_application(path):
    assert names_the_application(path.read_text()) == []


@pytest.mark.parametrize("path", [p for p in core_files() if p.suffix == ".py"], ids=lambda p: p.name)
def test_the_core_reads_only_its_own_and_standard_variables(path):
    names = environment_names(ast.parse(path.read_text()))
    foreign = {n for n in names if n not in STANDARD_VARIABLES and not n.startswith("ORCHESTRATOR_")}
    assert foreign == set()


def test_the_checks_see_what_they_look_for():
    assert names_the_application('LOG = logging.getLogger("tora_cosim.master")')
    code = 'import os\nos.environ.get("TORA_COSIM_X")\nos.environ["APP_Y"]\nNAME_VARIABLE = "APP_Z"'
    assert environment_names(ast.parse(code)) == {"TORA_COSIM_X", "APP_Y", "APP_Z"}
    assert environment_names(ast.parse((CORE / "environment.py").read_text())) >= {"ORCHESTRATOR_PURE_PYTHON"}


def test_the_master_speaks_no_fmi_version():
    text = (CORE / "master.py").read_text()
    assert re.findall(r"fmi[23]\w*", text) == []


def test_an_old_variable_name_is_read_as_the_new_one_with_one_line(capsys):
    renamed_environment._said.clear()
    environ = {"TORA_COSIM_PURE_PYTHON": "1"}
    renamed_environment.adopt_renamed_variables(environ)
    renamed_environment.adopt_renamed_variables(environ)
    assert environ[environment.PURE_PYTHON_VARIABLE] == "1"
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["tora-cosim: TORA_COSIM_PURE_PYTHON is deprecated (read until version 0.3.0),"
                     " use ORCHESTRATOR_PURE_PYTHON: read as ORCHESTRATOR_PURE_PYTHON"]


def test_a_new_name_that_is_set_wins_over_the_old_one(capsys):
    renamed_environment._said.clear()
    environ = {"TORA_COSIM_MAX_FMU_BYTES": "10", "ORCHESTRATOR_MAX_FMU_BYTES": "20"}
    renamed_environment.adopt_renamed_variables(environ)
    assert environ["ORCHESTRATOR_MAX_FMU_BYTES"] == "20"
    assert "it is ignored, ORCHESTRATOR_MAX_FMU_BYTES is set" in capsys.readouterr().err


def test_every_renamed_variable_is_one_the_core_reads():
    read = environment_names(ast.parse((CORE / "environment.py").read_text()))
    assert set(renamed_environment.RENAMED.values()) <= read
    assert all(old.startswith("TORA_COSIM_") for old in renamed_environment.RENAMED)


def test_the_command_line_reads_the_old_names(monkeypatch, capsys):
    from orchestrator.tora.cli import main

    renamed_environment._said.clear()
    monkeypatch.setenv("TORA_COSIM_MAX_XML_BYTES", "123")
    monkeypatch.setenv("ORCHESTRATOR_MAX_XML_BYTES", "")  # so that the teardown removes what main sets
    monkeypatch.delenv("ORCHESTRATOR_MAX_XML_BYTES")
    with pytest.raises(SystemExit):
        main(["--version"])
    assert os.environ["ORCHESTRATOR_MAX_XML_BYTES"] == "123"
    assert "TORA_COSIM_MAX_XML_BYTES is deprecated" in capsys.readouterr().err


def test_ssp_parameter_sets_carry_the_writers_annotation_and_any_reader_takes_it(tmp_path):
    from orchestrator.ssp import ComponentSpec, SspError, SystemSpec, load_ssp, write_ssp

    fmu = tmp_path / "A.fmu"
    fmu.write_bytes(b"not read by the writer")
    sets = {"fast": {"a": {"k": 2}}}
    for annotation in ("org.orchestrator.parameter-set", "org.example.parameter-set"):
        spec = SystemSpec("S", [ComponentSpec("a", fmu, {"k": 1})], [], step_size=0.01, parameter_sets=sets,
                          generation_tool="example", parameter_set_annotation=annotation)
        path = write_ssp(tmp_path / "S.ssp", spec)
        with load_ssp(path) as loaded:
            assert loaded.spec.parameter_sets["fast"]["a"]["k"] == "2"
            assert loaded.spec.components[0].start_values["k"] == "1"
    spec.parameter_set_annotation = "org.example.always"
    with pytest.raises(SspError, match="does not end in '.parameter-set'"):
        write_ssp(tmp_path / "T.ssp", spec)
