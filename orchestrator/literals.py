"""Numbers as the user writes them: one strict parser for every entry point.

Python's ``float()`` and ``int()`` accept more than a number: ``1_0`` (10), Arabic-Indic
and full-width digits (``٣``, ``１.５``), and surrounding Unicode white space; ``int()``
of a float text fails, so code that falls back to ``float()`` takes ``1e0`` as an
Integer.  What the command line (``--set``, ``--grid``, ``--stop-time``, ...), an SSP's
bindings and DefaultExperiment, and the Python API accept is the ASCII grammar of
xs:double and xs:int (the types FMI and SSP declare) instead:

* a **Real**: ``[+-]`` digits with an optional ``.`` fraction and ``e``/``E`` exponent,
  or ``inf``, ``infinity``, ``nan`` (any case, with a sign); a Python or numpy number;
* an **Integer**: ``[+-]`` digits only, so ``2.0``, ``1e0`` and ``2.5`` are refused, as
  is a Python float (even a whole one); a Python or numpy integer.  A Boolean is neither.

Blanks and tabs around the text are ignored.  Whether inf/nan is allowed is the caller's
business (the FMUs refuse non-finite parameters, a stop time must be finite).
"""

from __future__ import annotations

import numbers
import re
from typing import Callable

from .protocol import MasterError

__all__ = ["integer_option", "parse_integer", "parse_real", "real_option"]

_REAL = re.compile(r"[+-]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
                   re.IGNORECASE | re.ASCII)
_INTEGER = re.compile(r"[+-]?[0-9]+", re.ASCII)
_BLANKS = " \t"


def _is_boolean(value: object) -> bool:
    return isinstance(value, bool) or type(value).__name__ == "bool_"  # numpy's without importing numpy


def parse_real(value: object, what: str) -> float:
    """A Real from ASCII text or a number, else a one-line MasterError naming ``what``."""
    if isinstance(value, numbers.Real) and not _is_boolean(value):
        return float(value)
    if isinstance(value, str) and _REAL.fullmatch(value.strip(_BLANKS)):
        return float(value.strip(_BLANKS))
    raise MasterError(f"{what}: {value!r} is not a number (write ASCII digits, e.g. 0.5, -2, 1e-3)")


def parse_integer(value: object, what: str) -> int:
    """An Integer from ASCII integer text or an integral number (not a float), else a
    one-line MasterError naming ``what``."""
    if isinstance(value, numbers.Integral) and not _is_boolean(value):
        return int(value)
    if isinstance(value, str) and _INTEGER.fullmatch(value.strip(_BLANKS)):
        return int(value.strip(_BLANKS))
    raise MasterError(f"{what}: {value!r} is not an Integer (write an integer literal: 2, not 2.0, 2e0 or 2.5)")


def real_option(option: str) -> Callable[[str], float]:
    """An argparse ``type`` for ``option``: its MasterError passes through argparse (which
    catches only ValueError/TypeError) to the command's one-line report."""
    def real(text: str) -> float:
        return parse_real(text, option)

    return real


def integer_option(option: str) -> Callable[[str], int]:
    """:func:`real_option` for an Integer option."""
    def integer(text: str) -> int:
        return parse_integer(text, option)

    return integer
