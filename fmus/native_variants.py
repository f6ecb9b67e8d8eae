"""The native FMUs for every FMI version: ``build/`` holds the FMI 2.0 ones (from
fmus/build.py), ``build/fmi3/`` the FMI 3.0 co-simulation (and, for the plant, Model
Exchange) variants of the same models (plant, controller, sensor), with the same names, variables and value
references, and the same reference sets (``extra/org.fmi-standard.fmi-ls-ref/``).

The FMI 3.0 closed loop (``build/fmi3/ToraClosedLoopNative.fmu``, fmpy's container
around these two) is built by orchestrator/tora/system.py with fmus/closed_loop.py.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from .native_build import FMU_FOLDER, MODEL_IDENTIFIER, build_native_plant
from .native_controller import MODEL_IDENTIFIER as CONTROLLER_IDENTIFIER
from .native_controller import build_native_controller
from .native_sensor import MODEL_IDENTIFIER as SENSOR_IDENTIFIER
from .native_sensor import build_native_sensor
from .reference_sets import add_reference_sets

__all__ = ["FMI3_FOLDER", "build_native_fmi3", "hold_inputs"]

#: Below the build folder.
FMI3_FOLDER = "fmi3"


def build_native_fmi3(out_dir: Path, cc: str | None = None) -> dict[str, Path]:
    """Build ToraPlantNative.fmu, SsgfptControllerNative.fmu and ToraSensorNative.fmu
    for FMI 3.0 into out_dir (e.g. build/fmi3/); returns model name -> path.  Raises
    fmus.native_build.CompilerNotFound without a C compiler."""
    built = {}
    for name, build in ((MODEL_IDENTIFIER, build_native_plant), (CONTROLLER_IDENTIFIER, build_native_controller),
                        (SENSOR_IDENTIFIER, build_native_sensor)):
        built[name] = add_reference_sets(build(Path(out_dir), cc, version="3.0"), FMU_FOLDER / name)
    return built


def hold_inputs(source: Path, target: Path) -> Path:
    """Write the input file ``source`` (a reference set's ``<Model>_in.csv``: the row at
    t_k is what the FMU got for the step from t_k to t_k+1) as one that holds each row
    over its step: every row is repeated at the next row's time, which fmpy reads as a
    discontinuity.  This is the input a Model Exchange run needs to see what the
    co-simulation FMU saw (fmpy interpolates linearly between rows otherwise)."""
    with open(source, newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, data = rows[0], rows[1:]
    with open(target, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, quoting=csv.QUOTE_MINIMAL)
        writer.writerow(header)
        for row, following in zip(data, data[1:]):
            writer.writerow(row)
            writer.writerow([following[0], *row[1:]])
        if data:
            writer.writerow(data[-1])
    return Path(target)


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] != "hold":
        sys.exit("usage: python -m fmus.native_variants hold IN.csv OUT.csv")
    print(hold_inputs(Path(sys.argv[2]), Path(sys.argv[3])))
