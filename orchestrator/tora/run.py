"""``tora-cosim run``: one co-simulation streamed to a CSV, and its summary."""

from __future__ import annotations

import time as clock
from pathlib import Path
from typing import Mapping, Sequence

from ..observers import StopOnSignal
from .api import simulate
from .constants import UNITS
from .metrics import TrackingObserver

__all__ = ["run_and_summarize", "summary"]


def run_and_summarize(
    system: Path | None,
    *,
    output: Path,
    parameters: Mapping[str, object],
    replace: Mapping[str, Path],
    connect: Sequence[str] = (),
    unconnected: Sequence[str] = (),
    stop_time: float | None = None,
    step_size: float | None = None,
    algorithm: str = "gauss-seidel",
    parameter_set: str | None = None,
    output_interval: float | None = None,
    progress: bool = True,
) -> str:
    """Run the system into ``output`` (nothing kept in memory: the tracking errors are
    summed while it goes); Ctrl-C and SIGTERM stop it between two steps.  Returns the
    summary to print."""
    tracking = TrackingObserver()
    began = clock.perf_counter()
    with StopOnSignal() as guard:
        simulate(
            system,
            replace=replace,
            connect=connect,
            unconnected=unconnected,
            stop_time=stop_time,
            step_size=step_size,
            parameters=parameters,
            algorithm=algorithm,
            parameter_set=parameter_set,
            output=output,
            output_interval=output_interval,
            record=False,
            progress=progress,
            observers=[guard, tracking],
        )
    wall = clock.perf_counter() - began
    return summary(system or "the default system (user cache)", algorithm, tracking, wall, output)


def summary(system, algorithm: str, tracking, wall: float, output: Path) -> str:
    """One screen: what ran, how well each axis tracked, how fast (nothing of the run
    is kept in memory: the tracking errors were summed while it went)."""
    simulated = tracking.last_time - tracking.first_time
    lines = [
        f"system      {system}",
        f"algorithm   {algorithm}, {tracking.steps} steps to t = {tracking.last_time:g} s",
    ]
    errors = tracking.rms()
    ends = tracking.slot_end_errors() or {}
    if errors is not None:
        lines.append("RMS tracking error over the run (e_i = qN_i - q_i), and |e_i| at slot ends: max, last (slots)")
        for axis, value in errors.items():
            end = ends.get(axis)
            at_ends = (f"{end['max']:.3g}, {end['last']:.3g} {UNITS[axis]} ({end['slots']})" if end
                       else "no slot of this axis")
            lines.append(f"  q{axis}  {value:>12.6g} {UNITS[axis]:<3}     {at_ends}")
    factor = simulated / wall if wall > 0 else float("inf")
    lines.append(f"wall time   {wall:.3f} s with loading the FMUs (real-time factor {factor:.1f}x)")
    lines.append(f"results     {output}")
    return "\n".join(lines)
