"""The one shape of the application's systems: the closed loop's (system.py) and the
sensed loops' (sensed.py), written as tora-cosim's with the default experiment."""

from __future__ import annotations

from pathlib import Path

from ..protocol import Connection
from ..ssp import ComponentSpec, SystemSpec, fmu_connectors
from .constants import (
    DEFAULT_STEP_SIZE,
    DEFAULT_STOP_TIME,
    GENERATION_TOOL,
    JACOBI_PARAMETER_SET,
    PARAMETER_SET_ANNOTATION,
)

__all__ = ["application_system", "jacobi_set"]


def jacobi_set() -> dict[str, dict[str, object]]:
    """The Jacobi pairing: the torque reaches the plant one step late, so the controller
    pairs each response with the input of one more step back (docs/design.md, "Coupling")."""
    return {"controller": {"response_delay": 1}}


def application_system(name: str, fmus: dict[str, Path], instance_of_model: dict[str, str],
                       connections: list[Connection], parameter_sets: dict[str, dict[str, dict[str, object]]]) -> SystemSpec:
    """A system of these FMUs (model name -> file; model -> instance, in stepping order)
    with the default experiment, these connections and parameter sets, the Jacobi set
    the default."""
    from fmpy import read_model_description

    components = []
    for model, instance in instance_of_model.items():
        description = read_model_description(fmus[model], validate=False)
        inputs = [c.target_variable for c in connections if c.target_instance == instance]
        components.append(ComponentSpec(instance, fmus[model], connectors=fmu_connectors(description.modelVariables, inputs)))
    return SystemSpec(
        name,
        components,
        connections,
        step_size=DEFAULT_STEP_SIZE,
        start_time=0.0,
        stop_time=DEFAULT_STOP_TIME,
        parameter_sets=parameter_sets,
        # libcosim applies each component's first parameter set and cannot choose one;
        # its fixed-step algorithm is Jacobi, so that set is the Jacobi pairing.  Ecos
        # and our master apply it only when asked by name (docs/other-tools.md).
        default_parameter_set=JACOBI_PARAMETER_SET,
        generation_tool=GENERATION_TOOL,
        parameter_set_annotation=PARAMETER_SET_ANNOTATION,
    )
