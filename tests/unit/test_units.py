"""FMI 2.0 units (fmus/toolkit/units.py): each unit's base exponents are what its name spells.
In the built FMUs: tests/fmu/test_fmu_units.py."""

from __future__ import annotations

import pytest

from fmus.toolkit.units import BASE_UNITS


def spelled_exponents(name: str) -> dict[str, int]:
    """Base-unit exponents read off a unit's name: '.' multiplies, '/' divides, a trailing
    digit is a power, N is kg.m/s2, 1 is nothing."""
    derived = {"N": {"kg": 1, "m": 1, "s": -2}}
    total: dict[str, int] = {}
    numerator, _, denominator = name.partition("/")
    for sign, part in ((1, numerator), (-1, denominator)):
        for factor in filter(None, part.split(".")):
            symbol, power = factor.rstrip("0123456789"), factor[len(factor.rstrip("0123456789")):]
            if symbol == "" and power == "1":
                continue
            for base, exponent in derived.get(symbol, {symbol: 1}).items():
                total[base] = total.get(base, 0) + sign * exponent * int(power or 1)
    return {base: exponent for base, exponent in total.items() if exponent}


@pytest.mark.parametrize("unit", sorted(BASE_UNITS))
def test_each_units_base_exponents_are_what_its_name_spells(unit):
    assert BASE_UNITS[unit] == spelled_exponents(unit)
