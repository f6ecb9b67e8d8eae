"""Build SsgfptControllerNative.fmu: the SSGFPT controller in C, with no Python inside.

Its interface is that of the pythonfmu-built SsgfptController.fmu, taken from the
same Python definitions, never written twice by hand: the parameters from
``controller/parameters.py`` (``ControllerParameters`` and its field metadata), the
signals, ``x_star``, the description and the DefaultExperiment from the slave script
``fmus/SsgfptController/ssgfptcontroller_slave.py``.  The slave script imports names
that exist only inside its FMU, so it is read with :mod:`ast`, not imported.  The C
file's MODEL_VARIABLES table is checked against these definitions before compiling
(``python -m fmus.native_controller`` prints the table as it must read).
"""

from __future__ import annotations

import ast
import functools
import sys
from dataclasses import fields
from pathlib import Path

from .native_build import FMU_FOLDER, NativeBuildError, NativeFmu, build_native, describe, render_variable_table

__all__ = ["MODEL_IDENTIFIER", "SLAVE_SCRIPT", "SOURCE", "build_native_controller", "controller_fmu", "model_variables"]

MODEL_IDENTIFIER = "SsgfptControllerNative"
SOURCE = FMU_FOLDER / MODEL_IDENTIFIER / "ssgfptcontroller_native.c"
SLAVE_SCRIPT = FMU_FOLDER / "SsgfptController" / "ssgfptcontroller_slave.py"
_TYPES = {"float": "Real", "int": "Integer", "bool": "Boolean", "Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}


def _literal(node: ast.AST) -> object:
    """A constant, or the name of a variable type (Real, Integer, Boolean)."""
    if isinstance(node, ast.Name):
        return node.id
    return ast.literal_eval(node)


def slave_definitions(script: Path = SLAVE_SCRIPT) -> dict:
    """INPUTS, OUTPUTS, the x_star registration, the class's description and its
    DefaultExperiment, read from the slave script's syntax tree."""
    tree = ast.parse(script.read_text(encoding="utf-8"), filename=str(script))
    found: dict = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if name in ("INPUTS", "OUTPUTS"):
                found[name] = [tuple(_literal(item) for item in entry.elts) for entry in node.value.elts]
            elif name == "description" and isinstance(node.value, ast.Constant):
                found["description"] = node.value.value
            elif name == "default_experiment" and isinstance(node.value, ast.Call):
                found["default_experiment"] = {k.arg: ast.literal_eval(k.value) for k in node.value.keywords}
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in _TYPES
            and node.args
            and isinstance(node.args[0], ast.Constant)
        ):
            keywords = {k.arg: k.value for k in node.keywords}
            text = keywords.get("description")
            if not (isinstance(text, ast.Call) and getattr(text.func, "id", "") == "describe"):
                continue
            found.setdefault("calculated", []).append(
                {
                    "name": node.args[0].value,
                    "type": _TYPES[node.func.id],
                    "causality": keywords["causality"].attr,
                    "variability": keywords["variability"].attr,
                    "description": describe(*(ast.literal_eval(a) for a in text.args)),
                }
            )
    missing = {"INPUTS", "OUTPUTS", "calculated", "description", "default_experiment"} - set(found)
    if missing:
        raise NativeBuildError(f"{script.name}: cannot find {', '.join(sorted(missing))} in the slave script")
    return found


def model_variables() -> list[dict]:
    """The controller's variables in value-reference order, as SsgfptController.fmu
    declares them (pythonfmu numbers them in registration order): the parameters,
    x_star, the inputs, the outputs.  ``value`` is what the Python slave starts a
    variable without a start attribute with."""
    from controller.parameters import ControllerParameters

    slave = slave_definitions()
    defaults = ControllerParameters()
    variables = []
    for f in fields(ControllerParameters):
        kind = _TYPES.get(f.type if isinstance(f.type, str) else f.type.__name__)
        if kind is None:
            raise NativeBuildError(f"ControllerParameters.{f.name}: type {f.type} has no FMI type")
        variables.append(
            {
                "name": f.name,
                "type": kind,
                "causality": "parameter",
                "variability": f.metadata["variability"],
                "description": describe(f.metadata["description"], f.metadata["unit"]),
                "unit": f.metadata["unit"],
                "start": getattr(defaults, f.name),
            }
        )
    for v in slave["calculated"]:
        variables.append({**v, "start": None})
    for causality, signals, variability in (("input", slave["INPUTS"], None), ("output", slave["OUTPUTS"], "discrete")):
        for name, kind, text, unit, start in signals:
            variables.append(
                {
                    "name": name,
                    "type": _TYPES[kind],
                    "causality": causality,
                    "variability": variability,
                    "description": describe(text, unit),
                    "unit": unit,
                    "start": start if causality == "input" else None,
                    "value": start,
                }
            )
    return variables


def _default_experiment() -> dict:
    experiment = slave_definitions()["default_experiment"]
    return {"startTime": float(experiment["start_time"]), "stopTime": float(experiment["stop_time"]),
            "stepSize": float(experiment["step_size"])}


def _controller() -> NativeFmu:
    slave = slave_definitions()
    return NativeFmu(
        MODEL_IDENTIFIER,
        f"{slave['description']}; native C",
        SOURCE,
        "controller/parameters.py and ssgfptcontroller_slave.py",
        model_variables,
        _default_experiment(),
    )


@functools.lru_cache(maxsize=1)
def controller_fmu() -> NativeFmu:
    """The NativeFmu of the controller (the slave script is read on first use, not at import)."""
    return _controller()


def build_native_controller(out_dir: Path, cc: str | None = None, version: str = "2.0") -> Path:
    """Build SsgfptControllerNative.fmu (FMI ``version``) into out_dir and return its
    path (see fmus.native_build.build_native: CompilerNotFound without a C compiler)."""
    return build_native(controller_fmu(), out_dir, cc, version)


if __name__ == "__main__":
    sys.stdout.write(render_variable_table(model_variables()))
