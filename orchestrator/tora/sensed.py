"""The sensed closed loop: plant -> sensor -> controller, controller.Q1 -> plant.

``ToraClosedLoopSensed.ssp`` (pythonfmu FMUs) and ``ToraClosedLoopSensedNative.ssp``
(all native) put the sensor FMU ToraSensor (docs/fmus.md; spec in its README) between
the plant's nine outputs and the controller's inputs.  Its default is the identity, so
the sensed loop gives the two-FMU loop's results bit for bit under Gauss-Seidel and,
through the master's feedthrough rule (docs/design.md, "Direct feedthrough"), under
Jacobi too.  Stepping order: controller, plant, sensor (the controller first as in the
two-FMU loop; the sensor after the plant, so that it measures the plant's values of
the point it reports at).

Named parameter sets (docs/design.md, "The sensed system"): ``jacobi``
(controller.response_delay = 1, as in the two-FMU loop) and, for a sensor transport
delay of d steps on every channel, ``sensor-delay-<d>`` (response_delay = d) and
``jacobi-sensor-delay-<d>`` (response_delay = d + 1): the measured response then
belongs to the deformed input d steps further back.
"""

from __future__ import annotations

from pathlib import Path

from ..protocol import Connection
from ..ssp import SystemSpec, write_ssp
from .application_system import application_system, jacobi_set
from .constants import JACOBI_PARAMETER_SET

__all__ = [
    "CHANNELS",
    "NATIVE_SENSED_INSTANCE_OF_MODEL",
    "NATIVE_SENSED_SYSTEM_FILE",
    "SENSED_INSTANCE_OF_MODEL",
    "SENSED_SYSTEM_FILE",
    "SENSOR_DELAYS",
    "delay_set_name",
    "sensed_connections",
    "sensed_system_spec",
    "write_sensed_systems",
]

SENSED_SYSTEM_FILE = "ToraClosedLoopSensed.ssp"
NATIVE_SENSED_SYSTEM_FILE = "ToraClosedLoopSensedNative.ssp"
#: FMU model name -> instance name, in stepping order.
SENSED_INSTANCE_OF_MODEL = {"SsgfptController": "controller", "ToraPlant": "plant", "ToraSensor": "sensor"}
NATIVE_SENSED_INSTANCE_OF_MODEL = {"SsgfptControllerNative": "controller", "ToraPlantNative": "plant",
                                   "ToraSensorNative": "sensor"}
#: The sensor's channels: the plant's outputs of the same names (the controller's inputs).
CHANNELS = tuple(f"{kind}{axis}" for kind in ("q", "dq", "ddq") for axis in (1, 2, 3))
#: The sensor delays (in communication steps) that get parameter sets of their own.
SENSOR_DELAYS = (1, 2)


def sensed_connections() -> list[Connection]:
    """plant.X -> sensor.X, sensor.X_measured -> controller.X (nine channels), controller.Q1 -> plant.Q1."""
    connections = [Connection("plant", name, "sensor", name) for name in CHANNELS]
    connections += [Connection("sensor", f"{name}_measured", "controller", name) for name in CHANNELS]
    connections.append(Connection("controller", "Q1", "plant", "Q1"))
    return connections


def delay_set_name(delay: int, jacobi: bool = False) -> str:
    """The parameter set of a sensor delay of ``delay`` steps (Gauss-Seidel or Jacobi)."""
    return f"{'jacobi-' if jacobi else ''}sensor-delay-{delay}"


def parameter_sets() -> dict[str, dict[str, dict[str, object]]]:
    """jacobi, and per delay d: the sensor's delay on every channel with the response_delay that pairs it."""
    sets: dict[str, dict[str, dict[str, object]]] = {JACOBI_PARAMETER_SET: jacobi_set()}
    for delay in SENSOR_DELAYS:
        sensor = {f"delay_{name}": delay for name in CHANNELS}
        for jacobi in (False, True):
            sets[delay_set_name(delay, jacobi)] = {"controller": {"response_delay": delay + int(jacobi)},
                                                   "sensor": dict(sensor)}
    return sets


def sensed_system_spec(name: str, fmus: dict[str, Path], instance_of_model: dict[str, str]) -> SystemSpec:
    """The sensed loop of these FMUs with the default experiment and the parameter sets."""
    return application_system(name, fmus, instance_of_model, sensed_connections(), parameter_sets())


def write_sensed_systems(folder: Path, fmus: dict[str, Path]) -> list[Path]:
    """The sensed systems whose FMUs were all built (the native one needs a C compiler)."""
    written = []
    for file, name, models in ((SENSED_SYSTEM_FILE, "ToraClosedLoopSensed", SENSED_INSTANCE_OF_MODEL),
                               (NATIVE_SENSED_SYSTEM_FILE, "ToraClosedLoopSensedNative",
                                NATIVE_SENSED_INSTANCE_OF_MODEL)):
        if all(model in fmus for model in models):
            written.append(write_ssp(Path(folder) / file, sensed_system_spec(name, fmus, models)))
    return written
