"""Which slaves are direct-feedthrough: the model description says so, explicitly.

A Jacobi master that reads all outputs after all steps hands a feedthrough block
(a sensor, a gain) the inputs of the previous communication point, which adds a
step of delay per block.  :class:`orchestrator.master.Execution` removes it for the
slaves named here (see docs/design.md, "Coupling"): after the outputs are read it
sets their inputs again and reads their outputs again, without a step.

Only an explicit ``dependencies`` attribute of a ModelStructure output that names an
input counts (FMI 2.0 ``Outputs/Unknown``, FMI 3.0 ``Output``).  No attribute means
"may depend on everything" in the standard, and reading it so would change every
existing result; such FMUs are left alone.
"""

from __future__ import annotations

__all__ = ["declares_feedthrough"]


def declares_feedthrough(description) -> bool:
    """True if an output of this (fmpy) model description lists an input among its
    dependencies."""
    for unknown in getattr(description, "outputs", None) or ():
        dependencies = getattr(unknown, "dependencies", None)
        if dependencies and any(getattr(v, "causality", None) == "input" for v in dependencies):
            return True
    return False
