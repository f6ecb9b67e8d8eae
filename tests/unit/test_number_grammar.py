"""Numbers are read by one grammar (ASCII floats, integer literals) wherever they come in:
options, sweep ranges, Python values; a malformed one is one line (the traceback only with
--debug)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from orchestrator.fmu_slave import parse_value
from orchestrator.literals import parse_integer, parse_real
from orchestrator.protocol import MasterError
from orchestrator.tora.sweep import parse_values
from tests.cli_runs import cli as _cli
from tests.cli_runs import one_line_exit_2 as _one_line_exit_2

NOT_ASCII_NUMBERS = ["1_0", "\u0663", "\uff11.\uff15", "\u0663.5", "1\u00a0", "0x10", "e5", "1e", "", "--1"]


@pytest.mark.parametrize("text", NOT_ASCII_NUMBERS)
def test_what_is_no_ascii_number_is_refused(text):
    with pytest.raises(MasterError, match=re.escape(f"where: {text!r} is not a number")):
        parse_real(text, "where")
    with pytest.raises(MasterError, match="is not an Integer"):
        parse_integer(text, "where")


@pytest.mark.parametrize("text, value", [("2", 2.0), (" -7\t", -7.0), ("+.5", 0.5), ("5.", 5.0), ("1e-3", 1e-3),
                                         ("2.5E+2", 250.0), ("inf", np.inf), ("-Infinity", -np.inf)])
def test_the_ascii_float_grammar_is_taken(text, value):
    assert parse_real(text, "x") == value


def test_nan_is_a_real_and_numbers_from_python_pass():
    assert np.isnan(parse_real("NaN", "x"))
    assert parse_real(np.float32(0.5), "x") == 0.5 and parse_real(3, "x") == 3.0
    assert parse_integer(np.int16(-3), "x") == -3 and parse_integer(" 12 ", "x") == 12
    for boolean in (True, np.bool_(False)):
        with pytest.raises(MasterError):
            parse_real(boolean, "x")
        with pytest.raises(MasterError):
            parse_integer(boolean, "x")


@pytest.mark.parametrize("value", ["2.0", "1e0", "2.5", 2.0, 2.5, np.float64(1.0), "inf", "\u0663"])
def test_an_integer_is_an_integer_literal(value):
    """The documented answer (docs/usage.md): 2.0 is refused like 1e0 and 2.5, as text or a float."""
    with pytest.raises(MasterError, match=re.escape(f"controller.response_delay: {value!r} is not an Integer")):
        parse_value("Integer", value, "controller.response_delay")
    assert parse_value("Integer", "2", "x") == 2 == parse_value("Enumeration", 2, "x")


@pytest.mark.parametrize("text, expected", [
    ("1_0:2:3", "--grid x: '1_0' is not a number"),
    ("1:\u0663:3", "--grid x: '\u0663' is not a number"),
    ("1:2:3.0", "COUNT '3.0' is not a whole number"),
    ("1:2:1e0", "COUNT '1e0' is not a whole number"),
])
def test_sweep_ranges_are_read_strictly(text, expected):
    with pytest.raises(MasterError, match=re.escape(expected)):
        parse_values(text, "--grid x")


@pytest.mark.parametrize("arguments, option", [
    (["run", "--stop-time", "1_0"], "--stop-time"),
    (["run", "--step-size", "\u0663"], "--step-size"),
    (["run", "--output-interval", "\uff11.\uff15"], "--output-interval"),
    (["reproduce", "--stop-time", "3_0"], "--stop-time"),
    (["reproduce", "--map-axis", "2.0"], "--map-axis"),
    (["reproduce", "--workers", "1e0"], "--workers"),
    (["check", "result.csv", "--atol", "1_0"], "--atol"),
    (["check", "result.csv", "--rtol", "\u0660"], "--rtol"),
    (["sweep", "--stop-time", "\uff13"], "--stop-time"),
    (["sweep", "--samples", "1e0"], "--samples"),
    (["sweep", "--seed", "\u0663"], "--seed"),
    (["sweep", "--timeout", "6_0"], "--timeout"),
])
def test_a_malformed_number_in_an_option_is_one_line(capsys, arguments, option):
    value = arguments[arguments.index(option) + 1]
    code, err = _cli(arguments, capsys)
    _one_line_exit_2(code, err, f"{option}: {value!r} is not")


def test_debug_still_shows_the_traceback_of_a_malformed_option(capsys):
    code, err = _cli(["--debug", "run", "--stop-time", "1_0"], capsys)
    assert code == 2 and "Traceback" in err and err.splitlines()[-1].endswith("is not a number (write ASCII digits,"
                                                                              " e.g. 0.5, -2, 1e-3)")
