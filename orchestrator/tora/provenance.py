"""What produced a result: tool and package versions, the experiment, and the FMUs
that actually ran (read from the system file's own archive, not from out/)."""

from __future__ import annotations

import hashlib
import platform
from importlib import metadata
from pathlib import Path
from typing import Mapping

from ..fmu3_slave import exchange_type
from ..fmu_slave import parse_value, read_fmu_description
from ..session import split_instance_variable
from ..ssp import load_ssp

__all__ = ["fmus_of_system", "provenance", "resolved_parameters"]

#: Distributions whose versions shape a result.
PACKAGES = ("tora-cosim", "fmpy", "pythonfmu", "numpy")


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def fmus_of_system(system: Path) -> list[dict[str, str]]:
    """Instance, model name, GUID and SHA-256 of every FMU inside the system file."""
    rows = []
    with load_ssp(Path(system)) as loaded:
        for component in loaded.spec.components:
            description = read_fmu_description(component.fmu)
            rows.append({
                "instance": component.name,
                "model": description.modelName,
                "guid": description.guid,
                "sha256": hashlib.sha256(Path(component.fmu).read_bytes()).hexdigest(),
                "generation_tool": description.generationTool or "",
            })
    return rows


def resolved_parameters(system: Path, parameters: Mapping[str, object] | None = None) -> dict[str, dict]:
    """instance -> parameter -> value as a run starts it: the FMU's start value, the
    system file's binding over it, then ``parameters`` ("instance.name": value)."""
    values: dict[str, dict] = {}
    with load_ssp(Path(system)) as loaded:
        for component in loaded.spec.components:
            description = read_fmu_description(component.fmu)
            kinds = {}
            own = values.setdefault(component.name, {})
            for variable in description.modelVariables:
                if variable.causality == "parameter" and variable.start is not None:
                    kinds[variable.name] = exchange_type(variable.type)  # FMI 3.0's Float64 is a Real
                    own[variable.name] = parse_value(kinds[variable.name], variable.start, variable.name)
            for name, value in component.start_values.items():
                if name in kinds:
                    own[name] = parse_value(kinds[name], value, name)
    for key, value in (parameters or {}).items():
        instance, name = split_instance_variable(key)
        if instance in values and name in values[instance]:
            kind = type(values[instance][name])
            values[instance][name] = parse_value(
                {bool: "Boolean", int: "Integer", float: "Real"}.get(kind, "String"), value, key)
    return values


def provenance(
    system: Path, *, scenario: str, step_size: float, stop_time: float, algorithm: str,
    parameters: Mapping[str, object],
) -> dict:
    """The provenance block of a scenario's metrics.json."""
    versions = {name: _version(name) for name in PACKAGES}
    versions["python"] = platform.python_version()
    return {
        "versions": versions,
        "scenario": scenario,
        "system": str(system),
        "system_sha256": hashlib.sha256(Path(system).read_bytes()).hexdigest(),
        "step_size": step_size,
        "stop_time": stop_time,
        "algorithm": algorithm,
        "parameters": {name: str(value) for name, value in parameters.items()},
        "fmus": fmus_of_system(system),
    }
