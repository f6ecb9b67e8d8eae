"""What makes an FMI 3.0 FMU one this master cannot run, read from its model
description before anything is loaded (orchestrator.fmu_slave.read_fmu_description
asks; orchestrator.fmu3_slave runs the others)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["fmi3_refusal"]


def fmi3_refusal(path: Path, root) -> str | None:
    """One line saying why this FMI 3.0 FMU cannot run here (``root``: its parsed
    modelDescription.xml), or None: it has no CoSimulation interface (model exchange
    or Scheduled Execution only), or it has clocks (they need event mode)."""
    interfaces = [tag for tag in ("CoSimulation", "ModelExchange", "ScheduledExecution") if root.find(tag) is not None]
    if "CoSimulation" not in interfaces:
        offered = " and ".join(interfaces) or "no interface"
        return (f"{path}: an FMI 3.0 FMU with {offered} only; this master runs FMI 3.0 co-simulation"
                " (without event mode, clocks or Scheduled Execution)")
    variables = root.find("ModelVariables")
    clocks = [] if variables is None else [v.get("name") for v in variables if v.tag == "Clock" or v.get("clocks")]
    if clocks:
        more = f" and {len(clocks) - 1} more" if len(clocks) > 1 else ""
        return (f"{path}: an FMI 3.0 FMU with clocks ({clocks[0]!r}{more}); clocks need event mode, which this"
                " master does not offer")
    return None
