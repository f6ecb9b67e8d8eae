"""The plant's open-loop reference set: the hanging beam under torques that vary every step.

The closed-loop sets (:mod:`.references`) replay the upright beam, which is unstable:
any two integrators drift apart like e^(3.7 t), so a Model Exchange run under another
solver follows them for about a second only.  This set starts the beam hanging
(``q1_0 = pi``, passed as the set's start values, the way the closed-loop sets pass a
scenario's parameters) and drives all three axes with smooth torques sampled at each
communication point, so the swing stays bounded and a solver's error does not grow
exponentially: ``fmpy simulate`` of the native plant as Model Exchange (CVode, rtol
1e-10) on the held input reproduces ``_ref.csv`` within 1e-6 on q over the whole 5 s.

Same layout and files as the closed-loop sets (``fmus/<Model>/references/hanging-beam/
open-loop/``); ``_ref.csv`` is the co-simulation FMU's own output, run by fmpy on the
written ``_in.csv`` exactly as the readme's command runs it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import read_csv

from fmus.native_build import MODEL_IDENTIFIER as NATIVE_PLANT

from ..protocol import MasterError
from .constants import DEFAULT_STEP_SIZE
from .references import (
    CROSS_CHECK_STOP_TIME,
    PLANT_COLUMNS,
    PLANT_RTOL,
    _write_csv,
    fmpy_command,
    reference_folder,
)

__all__ = ["OPEN_LOOP_MODE", "OPEN_LOOP_MODELS", "OPEN_LOOP_SCENARIO", "OPEN_LOOP_START", "hanging_torques",
           "model_exchange_commands", "write_open_loop_set", "write_open_loop_sets"]

OPEN_LOOP_SCENARIO = "hanging-beam"
OPEN_LOOP_MODE = "open-loop"
#: The plants that carry the set (the pythonfmu plant and its native twin: the same numbers).
OPEN_LOOP_MODELS = ("ToraPlant", NATIVE_PLANT)
#: The set's start values: the beam hanging at rest.
OPEN_LOOP_START = {"q1_0": repr(math.pi)}
MODEL_EXCHANGE_RTOL = 1e-10


def hanging_torques(time: float) -> tuple[float, float, float]:
    """Q1, Q2, Q3 at a communication point: two tones on the beam (about its swing
    frequency and three times it), a slow one on the dial and the cart."""
    return (2.0 * math.sin(2.0 * time) + 0.8 * math.sin(5.3 * time + 1.0),
            0.3 * math.cos(1.7 * time),
            -0.5 * math.sin(0.9 * time))


def _times() -> list[float]:
    steps = round(CROSS_CHECK_STOP_TIME / DEFAULT_STEP_SIZE)
    return [k * DEFAULT_STEP_SIZE for k in range(steps + 1)]  # fmpy's communication points, exactly


def model_exchange_commands(model: str, folder: str, fmu: str) -> str:
    """The two commands (hold the input, then run as Model Exchange) of the set's readme."""
    held = "held.csv"
    start = " ".join(f"{name} {value}" for name, value in OPEN_LOOP_START.items())
    return (f"python -m fmus.native_variants hold {folder}{model}_in.csv {held}\n"
            f"fmpy simulate {fmu} --interface-type ModelExchange --solver CVode --relative-tolerance "
            f"{MODEL_EXCHANGE_RTOL!r} --input-file {held} --stop-time {CROSS_CHECK_STOP_TIME!r} "
            f"--output-interval {DEFAULT_STEP_SIZE!r} --start-values {start} --output-file {model}_me.csv")


def _set_folder(fmus_dir: Path, model: str) -> str:
    """The set's folder as a reader in the source checkout types it."""
    folder = reference_folder(fmus_dir, model, OPEN_LOOP_SCENARIO, OPEN_LOOP_MODE)
    return f"{folder.relative_to(Path(fmus_dir).parent).as_posix()}/"


def _readme(model: str, fmus_dir: Path) -> str:
    fmu, folder, output = f"build/{model}.fmu", _set_folder(fmus_dir, model), f"{model}_out.csv"
    command = fmpy_command(model, OPEN_LOOP_START, fmu, folder, output)
    text = (
        f"# {model}: reference set `{OPEN_LOOP_SCENARIO}` / `{OPEN_LOOP_MODE}`\n\n"
        f"{CROSS_CHECK_STOP_TIME:g} s at {DEFAULT_STEP_SIZE:g} s of the plant alone, open loop, the beam "
        "hanging at rest at the start (q1_0 = pi: stable, unlike the upright beam of the closed-loop sets). "
        f"`{model}_in.csv` holds the torques it was given: the row at t_k for the step from t_k to t_k + h. "
        f"`{model}_ref.csv` holds its outputs ({', '.join(PLANT_COLUMNS)}), every value at full precision "
        "(Python `repr`).\n\n"
        "Reproduce it with the FMU alone:\n\n"
        f"```\n{command}\n```\n\n"
        f"`{output}` then equals `{model}_ref.csv` exactly.\n"
    )
    where = "" if model == NATIVE_PLANT else f" (`{NATIVE_PLANT}.fmu`, the same plant in C)"
    return text + (
        f"\nAs Model Exchange{where}, under fmpy's CVode, on the input held over each step (fmpy "
        "interpolates between rows otherwise), q follows `_ref.csv` within 1e-6 over the whole run:\n\n"
        f"```\n{model_exchange_commands(NATIVE_PLANT, _set_folder(fmus_dir, NATIVE_PLANT), f'build/{NATIVE_PLANT}.fmu')}\n```\n"
    )


def write_open_loop_set(model: str, build_dir: Path, fmus_dir: Path) -> list[Path]:
    """Write one plant's open-loop set from its co-simulation FMU in build_dir."""
    fmu = Path(build_dir) / f"{model}.fmu"
    if not fmu.exists():
        raise MasterError(f"{fmu}: not built (run 'tora-cosim build --out {build_dir}')")
    folder = reference_folder(fmus_dir, model, OPEN_LOOP_SCENARIO, OPEN_LOOP_MODE)
    folder.mkdir(parents=True, exist_ok=True)
    times = _times()
    torques = np.array([hanging_torques(t) for t in times])
    inputs = _write_csv(folder / f"{model}_in.csv", ["time", "Q1", "Q2", "Q3"],
                        [np.array(times), *torques.T], ["Real"] * 4)
    result = simulate_fmu(str(fmu), fmi_type="CoSimulation", input=read_csv(str(inputs)),
                          start_values={name: float(value) for name, value in OPEN_LOOP_START.items()},
                          stop_time=CROSS_CHECK_STOP_TIME, step_size=DEFAULT_STEP_SIZE,
                          output_interval=DEFAULT_STEP_SIZE, output=list(PLANT_COLUMNS))
    if not np.array_equal(result["time"], np.array(times)):
        raise MasterError(f"{fmu}: the co-simulation run's rows are not the input's times")
    reference = _write_csv(folder / f"{model}_ref.csv", ["time", *PLANT_COLUMNS],
                           [result["time"], *(result[c] for c in PLANT_COLUMNS)], ["Real"] * (1 + len(PLANT_COLUMNS)))
    opt = folder / f"{model}_ref.opt"
    opt.write_text(f"StartTime, 0.0\nStopTime, {CROSS_CHECK_STOP_TIME!r}\nStepSize, {DEFAULT_STEP_SIZE!r}\n"
                   f"RelTol, {PLANT_RTOL!r}\n")
    readme = folder / "README.md"
    readme.write_text(_readme(model, Path(fmus_dir)))
    return [inputs, reference, opt, readme]


def write_open_loop_sets(build_dir: Path, fmus_dir: Path, models: tuple[str, ...] = OPEN_LOOP_MODELS) -> list[Path]:
    """The open-loop set of every plant in ``models``."""
    return [path for model in models if model in OPEN_LOOP_MODELS
            for path in write_open_loop_set(model, build_dir, fmus_dir)]
