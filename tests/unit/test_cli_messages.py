"""The command line's answers that need no FMU and no child process: usage and suggestions,
help examples, no traceback without --debug, a FIFO refused at once, references never
written into an installed package, CI in virtual environments of its own."""

from __future__ import annotations

import os

import pytest

from orchestrator.protocol import MasterError
from orchestrator.tora.references import refuse_installed_package
from tests.cli_runs import cli_streams as _cli
from tests.paths import ROOT


def test_without_debug_no_traceback_even_for_an_unexpected_error(tmp_path, capsys, monkeypatch):
    import orchestrator.tora.run as run_module

    def defect(*args, **kwargs):
        raise ZeroDivisionError("a defect")

    monkeypatch.setattr(run_module, "run_and_summarize", defect)
    code, _, err = _cli(["run", "--output", str(tmp_path / "r.csv")], capsys)
    assert code == 1 and err == "tora-cosim: internal error: ZeroDivisionError: a defect (--debug shows where)"


def test_an_option_typo_gets_the_subcommands_usage_and_a_suggestion(capsys):
    code, _, err = _cli(["run", "--stop-tme", "3"], capsys)
    assert code == 2 and err.startswith("usage: tora-cosim run ")
    assert "unrecognized arguments: --stop-tme (did you mean --stop-time?)" in err


def test_run_help_has_examples(capsys):
    code, out, _ = _cli(["run", "--help"], capsys)
    assert code == 0 and "examples:" in out and "tora-cosim run --stop-time 5" in out and "--debug" in out


def test_check_of_a_fifo_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    code, _, err = _cli(["check", str(fifo)], capsys)
    assert code == 2 and "not a regular file" in err


def test_references_refuse_to_write_into_an_installed_package(tmp_path):
    installed = tmp_path / "lib" / "python3.11" / "site-packages" / "fmus"
    installed.mkdir(parents=True)
    with pytest.raises(MasterError, match="is installed, not a source checkout.*--fmus-dir"):
        refuse_installed_package(installed)
    refuse_installed_package(ROOT / "fmus")  # this source checkout is fine


def test_the_references_command_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    import orchestrator.tora.references as references

    installed = tmp_path / "site-packages" / "fmus"
    installed.mkdir(parents=True)
    monkeypatch.setattr(references, "FMU_FOLDER", installed)
    code, _, err = _cli(["references"], capsys)
    assert code == 2 and "is installed, not a source checkout" in err
    assert list(installed.iterdir()) == []


def test_ci_uses_virtual_environments_of_its_own():
    """The README's test command in one temporary environment, the floor job in another, both and
    every temporary file of the run in one folder that the run removes."""
    script = (ROOT / ".ci" / "run").read_text()
    assert "rm -rf .venv" not in script and 'work="$(mktemp -d' in script and "trap 'rm -rf \"$work\"' EXIT" in script
    assert 'venv="$work/venv"' in script and 'floor="$work/floor"' in script and 'export TMPDIR="$work/tmp"' in script
    assert "pip install '.[test]' && ruff check . && python -m pytest" in script
    assert "pip install -c \"$floor/constraints.txt\" '.[test-core]'" in script and "python -m pytest tests/unit)" in script
