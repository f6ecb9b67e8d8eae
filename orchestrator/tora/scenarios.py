"""The named scenarios of ``tora-cosim reproduce``: nominal motions as data.

A scenario is a set of parameter overrides on top of the FMU defaults (which stay the
paper's Table 2 and the ``independent`` motions).  docs/design.md section 5 says what
each scenario can and cannot show and why (the plant's two conservation laws).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from ..protocol import MasterError

__all__ = ["OVERRIDES", "SCENARIOS", "Scenario", "scenario_named", "selected_scenarios"]


@dataclass(frozen=True)
class Scenario:
    """A name, the parameter overrides that make it, and what it can show."""

    name: str
    overrides: Mapping[str, object] = field(default_factory=dict)
    shows: str = ""
    cannot_show: str = ""


SCENARIOS: dict[str, Scenario] = {
    scenario.name: scenario
    for scenario in (
        Scenario(
            "independent",
            {},
            shows="convergence of each axis within its own slot (slot-end errors)",
            cannot_show=(
                "the vicinity claim: from rest the plant keeps q2 = -q1 and q3 = -mL sin q1/(m+M), so three "
                "unrelated motions cannot all be near at once"
            ),
        ),
        Scenario(
            "near-consistent",
            {
                "controller.qN2_amp": -0.35,
                "controller.qN2_omega": 0.8,
                "controller.qN3_amp": -0.10,
                "controller.qN3_omega": 0.8,
            },
            shows="the vicinity claim: motions that contradict the conservation laws only a little",
            cannot_show="anything about genuinely independent goals (all three motions share one frequency)",
        ),
    )
}
#: Each scenario's overrides of the FMU defaults, "instance.variable" -> value.
OVERRIDES: dict[str, dict[str, object]] = {name: dict(case.overrides) for name, case in SCENARIOS.items()}


def scenario_named(name: str) -> Scenario:
    """The scenario of that name; a usage error naming the choices otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise MasterError(f"--scenario {name!r}: unknown scenario (choose from {', '.join(SCENARIOS)})") from None


def selected_scenarios(name: str | None) -> list[Scenario]:
    """One scenario by name, or all of them (None)."""
    return list(SCENARIOS.values()) if name is None else [scenario_named(name)]
