"""Cross-check reference sets: each FMU reproducible alone, and the committed check.

Nothing calls the writer implicitly: ``tora-cosim references`` (in a source checkout)
is the one way the sets change.  Per FMU, scenario and mode (the layout of
:mod:`fmus.toolkit.reference_sets`)::

    fmus/<Model>/references/<scenario>/<mode>/<Model>_in.csv    inputs the FMU saw (if it has inputs)
                                              <Model>_ref.csv   its outputs (REFERENCE_MODELS columns)
                                              <Model>_ref.opt   StartTime, StopTime, StepSize, RelTol
                                              README.md         the fmpy command that reproduces it

A block's inputs are taken from the closed loop of the default system (Gauss-Seidel,
the controller first): the row at t_k of ``_in.csv`` holds what the block was given
for its step from t_k to t_k + h, which is how ``fmpy simulate --input-file`` applies
a table to a co-simulation FMU (the value interpolated at the communication point
t_k, exact on the table's own times).  So the plant's Q1 at t_k is the controller's
output of cycle k, written in the closed loop's row k + 1; the controller's q, dq,
ddq at t_k are the plant's outputs at t_k.  Every value is written with ``repr``
(round-trip exact), and each file stays within the cross-check rules' 1 MB, which is
what sets the stop time.  The closed-loop FMU has no inputs; its set comes from our
master's Jacobi run with the Jacobi parameter set, which it matches bit for bit.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import read_csv

from fmus.build import FMU_FOLDER
from fmus.toolkit.reference_sets import REFERENCES_FOLDER

from ..fmu3_slave import exchange_type
from ..fmu_slave import parse_value, read_fmu_description
from ..protocol import MasterError
from .api import simulate
from .constants import (
    DEFAULT_BUILD_DIR,
    DEFAULT_STEP_SIZE,
    INSTANCE_OF_MODEL,
    JACOBI_PARAMETER_SET,
    MODE_PARAMETER,
    MODES,
    NATIVE_SYSTEM_FILE,
    SYSTEM_FILE,
)
from .scenarios import OVERRIDES
from .system import closed_loop_connections

__all__ = [
    "CROSS_CHECK_STOP_TIME",
    "OPEN_LOOP_MODE",
    "OPEN_LOOP_MODELS",
    "OPEN_LOOP_SCENARIO",
    "OPEN_LOOP_START",
    "REFERENCE_MODELS",
    "ReferenceModel",
    "fmpy_command",
    "reference_folder",
    "refuse_installed_package",
    "regenerate_references",
    "write_open_loop_sets",
    "write_references",
]

DEFAULT_SCENARIO = "independent"
DEFAULT_MODE = "adaptive"
#: One rotation of the default (2, 2, 1) s slots; the controller's _in.csv (nine
#: inputs at repr precision) then stays just below the 1 MB the cross-check rules allow.
CROSS_CHECK_STOP_TIME = 5.0
MAX_FILE_BYTES = 1_000_000
#: qN columns within this of a scenario's are that scenario (they differ by >= 0.05).
SCENARIO_TOLERANCE = 1e-9
PLANT_RTOL = 1e-10
PLANT_COLUMNS = ("q1", "q2", "q3", "dq1", "dq2", "dq3")
CONTROLLER_COLUMNS = ("Q1", "active_axis", "adaptivity_on", "qN1", "qN2", "qN3", "ddq_des", "ddq_deformed")
#: The closed loop's set keeps the plant's state and the controller's first three
#: (Q1, active_axis, adaptivity_on): all of them would pass 1 MB.


CLOSED_LOOP_COLUMNS = tuple(f"plant.{c}" for c in PLANT_COLUMNS) + tuple(f"controller.{c}" for c in CONTROLLER_COLUMNS[:3])
SENSOR_COLUMNS = tuple(f"{kind}{i}_measured" for kind in ("q", "dq", "ddq") for i in (1, 2, 3))
#: The sensor of the sets: every stage on (noise on all nine channels, bias, quantization, delays, low-pass).
SENSOR_PARAMETERS = (
    ("seed", "26"),
    *((f"sigma_q{i}", "0.0001") for i in (1, 2, 3)), *((f"sigma_dq{i}", "0.001") for i in (1, 2, 3)),
    *((f"sigma_ddq{i}", "0.1") for i in (1, 2, 3)),
    ("bias_q3", "0.002"), ("bias_ddq2", "-0.05"), ("quantum_q1", "1e-05"), ("quantum_q2", "1e-05"),
    ("quantum_dq3", "0.0001"), ("delay_ddq1", "2"), ("delay_q2", "1"), ("tau_ddq3", "0.01"), ("tau_dq1", "0.002"),
)


@dataclass(frozen=True)
class ReferenceModel:
    """An FMU with reference sets: out/<name>.fmu, the instance of the system it
    stands in for (None: it is that whole closed loop, as one FMU), its columns and
    the system file (in the build folder) its sets come from.

    A block that is not in the default closed loop (the sensor) takes its inputs from
    another model's committed set instead (``inputs_of``: the same columns of that
    model's ``_in.csv``) and is run alone, with ``parameters`` as start values; its sets
    then need start values, so it stays out of the cross-check layout."""

    name: str
    instance: str | None
    columns: tuple[str, ...]
    system: str = SYSTEM_FILE
    inputs_of: str | None = None
    parameters: tuple[tuple[str, str], ...] = ()


#: Every FMU of the project that ships reference sets (one entry per FMU).
REFERENCE_MODELS = (
    ReferenceModel("ToraPlant", "plant", PLANT_COLUMNS),
    ReferenceModel("ToraPlantNative", "plant", PLANT_COLUMNS),
    ReferenceModel("SsgfptController", "controller", CONTROLLER_COLUMNS),
    ReferenceModel("SsgfptControllerNative", "controller", CONTROLLER_COLUMNS),
    ReferenceModel("CompromiseController", "controller", CONTROLLER_COLUMNS + ("q1_target",)),
    ReferenceModel("ToraClosedLoop", None, CLOSED_LOOP_COLUMNS),
    ReferenceModel("ToraClosedLoopNative", None, CLOSED_LOOP_COLUMNS, NATIVE_SYSTEM_FILE),
    ReferenceModel("ToraSensor", "sensor", SENSOR_COLUMNS, inputs_of="SsgfptController", parameters=SENSOR_PARAMETERS),
    ReferenceModel("ToraSensorNative", "sensor", SENSOR_COLUMNS, inputs_of="SsgfptController",
                   parameters=SENSOR_PARAMETERS),
)


def _model(name: str) -> ReferenceModel:
    for model in REFERENCE_MODELS:
        if model.name == name:
            return model
    raise MasterError(f"no reference sets for model {name!r} (known: {', '.join(m.name for m in REFERENCE_MODELS)})")


def reference_folder(fmus_dir: Path, model: str, scenario: str, mode: str) -> Path:
    return Path(fmus_dir) / model / REFERENCES_FOLDER / scenario / mode


def _literal(value: object) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def start_values(model: ReferenceModel, scenario: str, mode: str, fmu: Path) -> dict[str, str]:
    """What ``--start-values`` gives the FMU alone: the scenario's and the mode's values
    that differ from the FMU's own defaults, under the FMU's own names (a block) or the
    container's (the closed loop); the plants' open-loop set has its own start."""
    if (scenario, mode) == (OPEN_LOOP_SCENARIO, OPEN_LOOP_MODE):
        return dict(OPEN_LOOP_START)
    values = {**OVERRIDES[scenario], MODE_PARAMETER: MODES[mode]}
    if model.instance is not None:
        prefix = f"{model.instance}."
        values = {name[len(prefix):]: value for name, value in values.items() if name.startswith(prefix)}
        values.update(model.parameters)
    declared = {v.name: v for v in read_fmu_description(fmu).modelVariables}
    changed = {}
    for name, value in values.items():
        variable = declared.get(name)
        if variable is None:
            raise MasterError(f"{fmu}: no variable {name!r} for scenario {scenario!r}, mode {mode!r}")
        kind = exchange_type(variable.type)  # FMI 3.0's Float64 is a Real
        given = _literal(parse_value(kind, value, f"{model.name}.{name}"))
        if _literal(parse_value(kind, variable.start, f"{model.name}.{name}")) != given:
            changed[name] = given
    return changed


def fmpy_command(model: str, values: Mapping[str, str], fmu: str, folder: str, output: str) -> str:
    """The ``fmpy simulate`` command that reproduces a reference set; ``fmu`` and
    ``folder`` (of the set's files) as the reader will type them."""
    entry = _model(model)
    parts = ["fmpy", "simulate", fmu]
    if entry.instance is not None:
        parts += ["--input-file", f"{folder}{model}_in.csv"]
    parts += ["--stop-time", repr(CROSS_CHECK_STOP_TIME), "--output-interval", repr(DEFAULT_STEP_SIZE),
              "--output-file", output]
    if values:
        parts.append("--start-values")
        for name, value in values.items():
            parts += [name, value]
    return shlex.join(parts)


def _write_csv(path: Path, columns: list[str], data: list[np.ndarray], kinds: list[str]) -> Path:
    with open(path, "w") as out:
        out.write(",".join(f'"{name}"' for name in columns) + "\n")
        for row in zip(*data):
            out.write(",".join(repr(float(v)) if kind == "Real" else str(int(v)) for v, kind in zip(row, kinds)) + "\n")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise MasterError(f"{path}: {path.stat().st_size} bytes, more than the cross-check rules' 1 MB: "
                          "shorten CROSS_CHECK_STOP_TIME or drop columns")
    return path


def _block_inputs(model: ReferenceModel, fmu: Path, frame) -> tuple[list[str], list[np.ndarray], list[str]]:
    """The block's inputs per communication point, from the Gauss-Seidel closed loop."""
    order = list(INSTANCE_OF_MODEL.values())  # the stepping order of the default system
    sources = {c.target_variable: c for c in closed_loop_connections() if c.target_instance == model.instance}
    names, data, kinds = [], [], []
    for variable in read_fmu_description(fmu).modelVariables:
        if variable.causality != "input":
            continue
        connection = sources.get(variable.name)
        if connection is None:  # unconnected: it keeps its start value
            column = np.full(len(frame), float(variable.start or 0.0))
        else:
            column = frame[f"{connection.source_instance}.{connection.source_variable}"].to_numpy()
            if order.index(connection.source_instance) < order.index(model.instance):
                # stepped before this block: its output after step k drives step k
                column = np.append(column[1:], column[-1])
        names.append(variable.name)
        data.append(column)
        kinds.append(exchange_type(variable.type))
    return names, data, kinds


def _run_alone(model: ReferenceModel, fmu: Path, fmus_dir: Path, scenario: str, mode: str):
    """A block outside the default loop, run by fmpy on the inputs of ``model.inputs_of``'s
    set (exactly what its readme's ``fmpy simulate`` does): (time, names, inputs, kinds, outputs)."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    source = reference_folder(fmus_dir, model.inputs_of, scenario, mode) / f"{model.inputs_of}_in.csv"
    if not source.exists():
        raise MasterError(f"{source}: missing (write the sets of {model.inputs_of} first)")
    table = read_csv(str(source))
    names = [v.name for v in read_fmu_description(fmu).modelVariables if v.causality == "input"]
    inputs = np.zeros(len(table), dtype=[("time", np.float64)] + [(name, np.float64) for name in names])
    for name in ("time", *names):
        inputs[name] = table[name]
    declared = {v.name: v for v in read_fmu_description(fmu).modelVariables}
    values = {name: parse_value(exchange_type(declared[name].type), value, f"{model.name}.{name}")
              for name, value in model.parameters}
    result = simulate_fmu(str(fmu), start_values=values, input=inputs, stop_time=CROSS_CHECK_STOP_TIME,
                          output_interval=DEFAULT_STEP_SIZE, output=list(model.columns))
    return (inputs["time"], names, [inputs[name] for name in names], ["Real"] * len(names),
            result["time"], [result[c] for c in model.columns])


def write_reference_set(model: ReferenceModel, build_dir: Path, fmus_dir: Path, scenario: str, mode: str) -> list[Path]:
    """Run the closed loop for one scenario and mode and write one model's set."""
    build_dir = Path(build_dir)
    fmu = build_dir / f"{model.name}.fmu"
    if not fmu.exists():
        raise MasterError(f"{fmu}: not built (run 'tora-cosim build --out {build_dir}')")
    if model.inputs_of is not None:
        return _write_alone_set(model, fmu, Path(fmus_dir), scenario, mode)
    parameters = {**OVERRIDES[scenario], MODE_PARAMETER: MODES[mode]}
    run = dict(stop_time=CROSS_CHECK_STOP_TIME, step_size=DEFAULT_STEP_SIZE, parameters=parameters)
    if model.instance is None:
        run.update(algorithm="jacobi", parameter_set=JACOBI_PARAMETER_SET)
    elif INSTANCE_OF_MODEL.get(model.name) != model.instance:
        run.update(replace={model.instance: fmu})
    frame = simulate(build_dir / model.system, **run)
    folder = reference_folder(fmus_dir, model.name, scenario, mode)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    time = frame["time"].to_numpy()
    if model.instance is not None:
        names, data, kinds = _block_inputs(model, fmu, frame)
        written.append(_write_csv(folder / f"{model.name}_in.csv", ["time", *names], [time, *data], ["Real", *kinds]))
        result_columns = [f"{model.instance}.{c}" for c in model.columns]
    else:
        result_columns = list(model.columns)
    kinds = ["Real" if frame[c].dtype.kind == "f" else "Integer" for c in result_columns]
    written.append(_write_csv(folder / f"{model.name}_ref.csv", ["time", *model.columns],
                              [time, *(frame[c].to_numpy() for c in result_columns)], ["Real", *kinds]))
    opt = folder / f"{model.name}_ref.opt"
    opt.write_text(f"StartTime, 0.0\nStopTime, {CROSS_CHECK_STOP_TIME!r}\nStepSize, {DEFAULT_STEP_SIZE!r}\n"
                   f"RelTol, {PLANT_RTOL!r}\n")
    readme = folder / "README.md"
    readme.write_text(set_readme(model.name, scenario, mode, start_values(model, scenario, mode, fmu),
                                 fmu=f"out/{model.name}.fmu",
                                 folder=f"{folder.relative_to(fmus_dir.parent).as_posix()}/"))
    return [*written, opt, readme]


def _write_alone_set(model: ReferenceModel, fmu: Path, fmus_dir: Path, scenario: str, mode: str) -> list[Path]:
    time, names, data, kinds, result_time, outputs = _run_alone(model, fmu, fmus_dir, scenario, mode)
    folder = reference_folder(fmus_dir, model.name, scenario, mode)
    folder.mkdir(parents=True, exist_ok=True)
    written = [_write_csv(folder / f"{model.name}_in.csv", ["time", *names], [time, *data], ["Real", *kinds]),
               _write_csv(folder / f"{model.name}_ref.csv", ["time", *model.columns], [result_time, *outputs],
                          ["Real"] * (1 + len(outputs)))]
    opt = folder / f"{model.name}_ref.opt"
    opt.write_text(f"StartTime, 0.0\nStopTime, {CROSS_CHECK_STOP_TIME!r}\nStepSize, {DEFAULT_STEP_SIZE!r}\n"
                   f"RelTol, {PLANT_RTOL!r}\n")
    readme = folder / "README.md"
    readme.write_text(set_readme(model.name, scenario, mode, start_values(model, scenario, mode, fmu),
                                 fmu=f"out/{model.name}.fmu",
                                 folder=f"{folder.relative_to(fmus_dir.parent).as_posix()}/"))
    return [*written, opt, readme]


def set_readme(model: str, scenario: str, mode: str, values: Mapping[str, str], fmu: str, folder: str) -> str:
    """The readme of a reference set: what it is and the command that reproduces it."""
    entry = _model(model)
    output = f"{model}_out.csv"
    command = fmpy_command(model, values, fmu, folder, output)
    if entry.instance is None:
        origin = "the closed loop as one FMU (the container steps Jacobi-like, controller.response_delay = 1)"
        inputs = "It has no inputs."
    elif entry.inputs_of is not None:
        origin = (f"the `{entry.instance}` alone, every stage on (the start values below), fed with the plant's "
                  f"outputs in the default closed loop (the inputs of {entry.inputs_of}'s set)")
        inputs = (f"`{model}_in.csv` holds them: the row at t_k is what it was given at t_k. fmpy reads the "
                  "outputs after each step, before it sets the next row, so for this direct-feedthrough FMU "
                  f"the row at t_k+1 of `{model}_ref.csv` is point k+1 evaluated with the inputs of t_k "
                  "(the delays, the noise and the filters are those of the rows).")
    else:
        origin = f"the `{entry.instance}` block of the default closed loop (Gauss-Seidel, the controller first)"
        inputs = (f"`{model}_in.csv` holds the inputs it saw: the row at t_k is what it was given for the "
                  "step from t_k to t_k + h.")
    return (
        f"# {model}: reference set `{scenario}` / `{mode}`\n\n"
        f"{CROSS_CHECK_STOP_TIME:g} s at {DEFAULT_STEP_SIZE:g} s of {origin}. {inputs} "
        f"`{model}_ref.csv` holds its outputs ({', '.join(entry.columns)}), every value at full "
        "precision (Python `repr`).\n\n"
        "Reproduce it with the FMU alone:\n\n"
        f"```\n{command}\n```\n\n"
        f"`{output}` then equals `{model}_ref.csv` exactly in every column the two share "
        "(fmpy writes Booleans as True/False).\n"
    )


def write_references(build_dir: Path, fmus_dir: Path, models=REFERENCE_MODELS) -> list[Path]:
    """Every reference set of every model (scenarios x modes), and the plants' open-loop set."""
    closed_loop = [
        path
        for model in models
        for scenario in OVERRIDES
        for mode in MODES
        for path in write_reference_set(model, build_dir, Path(fmus_dir), scenario, mode)
    ]
    return closed_loop + write_open_loop_sets(build_dir, Path(fmus_dir), tuple(m.name for m in models))


# -- the plants' open-loop set ---------------------------------------------------------------
# The closed-loop sets replay the upright beam, which is unstable: any two integrators
# drift apart like e^(3.7 t), so a Model Exchange run under another solver follows them
# for about a second only.  This set starts the beam hanging (q1_0 = pi, passed as the
# set's start values, as a scenario's parameters are) and drives all three axes with
# smooth torques sampled at each communication point: the swing stays bounded, and
# fmpy's CVode (rtol 1e-10) on the native plant as Model Exchange, on the held input,
# follows _ref.csv within 1e-6 on q over the whole 5 s.  _ref.csv is the co-simulation
# FMU's own output, run by fmpy on the written _in.csv as the readme's command runs it.

NATIVE_PLANT = "ToraPlantNative"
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
    return (f"python -m fmus.toolkit.model_exchange hold {folder}{model}_in.csv {held}\n"
            f"fmpy simulate {fmu} --interface-type ModelExchange --solver CVode --relative-tolerance "
            f"{MODEL_EXCHANGE_RTOL!r} --input-file {held} --stop-time {CROSS_CHECK_STOP_TIME!r} "
            f"--output-interval {DEFAULT_STEP_SIZE!r} --start-values {start} --output-file {model}_me.csv")


def _set_folder(fmus_dir: Path, model: str) -> str:
    """The set's folder as a reader in the source checkout types it."""
    folder = reference_folder(fmus_dir, model, OPEN_LOOP_SCENARIO, OPEN_LOOP_MODE)
    return f"{folder.relative_to(Path(fmus_dir).parent).as_posix()}/"


def _readme(model: str, fmus_dir: Path) -> str:
    fmu, folder, output = f"out/{model}.fmu", _set_folder(fmus_dir, model), f"{model}_out.csv"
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
        f"```\n{model_exchange_commands(NATIVE_PLANT, _set_folder(fmus_dir, NATIVE_PLANT), f'out/{NATIVE_PLANT}.fmu')}\n```\n"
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


def regenerate_references(build_dir: Path | None = None, fmus_dir: Path | None = None) -> list[Path]:
    """``tora-cosim references``: build the FMUs (unless a build folder is given),
    rewrite the reference sets under ``fmus_dir`` (default: the fmus package of a
    source checkout; refused in an installed one)."""
    from .system import build_default_system

    if fmus_dir is None:
        refuse_installed_package(FMU_FOLDER)
    if build_dir is None:
        build_dir = DEFAULT_BUILD_DIR
        build_default_system(build_dir)
    return write_references(Path(build_dir), Path(fmus_dir or FMU_FOLDER))


def refuse_installed_package(folder: Path) -> None:
    """The committed references may be rewritten in a source checkout only: in an
    installed package they are what ``check`` compares with by default, and a
    rewrite would make every later check pass against the rewriting run."""
    folder = Path(folder).resolve()
    installed = any(part in ("site-packages", "dist-packages") for part in folder.parts)
    if installed or not (folder.parent / "pyproject.toml").exists():
        raise MasterError(
            f"{folder}: the fmus package is installed, not a source checkout; 'tora-cosim references' would"
            " rewrite the references that 'check' uses. Run it in a source checkout, or write them elsewhere"
            " with --fmus-dir DIR"
        )
