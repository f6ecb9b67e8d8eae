"""The input a Model Exchange run needs to see what the co-simulation FMU saw.

A reference set's ``<Model>_in.csv`` holds, in the row at t_k, what the FMU got for
the step from t_k to t_k+1; fmpy interpolates linearly between rows, so a Model
Exchange run of the same file would see other inputs.  :func:`hold_inputs` writes it
as a file that holds each row over its step::

    python -m fmus.toolkit.model_exchange hold IN.csv OUT.csv
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

__all__ = ["hold_inputs", "main"]

USAGE = "usage: python -m fmus.toolkit.model_exchange hold IN.csv OUT.csv"


def hold_inputs(source: Path, target: Path) -> Path:
    """Write the input file ``source`` as one that holds each row over its step: every
    row is repeated at the next row's time, which fmpy reads as a discontinuity."""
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


def main(arguments: list[str], usage: str = USAGE) -> None:
    """``hold IN.csv OUT.csv``: print the path written."""
    if len(arguments) != 3 or arguments[0] != "hold":
        sys.exit(usage)
    print(hold_inputs(Path(arguments[1]), Path(arguments[2])))


if __name__ == "__main__":
    main(sys.argv[1:])
