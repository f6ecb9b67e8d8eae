"""The sensor's plain model for the tests, imported from its FMU folder by path
(``fmus/ToraSensor/torasensor_model.py`` ships inside the FMU, in no package)."""

from __future__ import annotations

from tests.paths import ROOT, load_module_by_path

model = load_module_by_path(ROOT / "fmus" / "ToraSensor" / "torasensor_model.py", "tests_torasensor_model")
Sensor, SensorParameters = model.Sensor, model.SensorParameters
NAMES = model.CHANNEL_NAMES


def run_sensor(sensor: Sensor, rows, step: float = 0.001) -> list[list[float]]:
    """Read the outputs at each point, then commit it (a master's get, then doStep)."""
    out = []
    for x in rows:
        y = sensor.outputs(x)
        sensor.commit(x, y, step)
        out.append(y)
    return out
