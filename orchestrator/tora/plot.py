"""``tora-cosim plot RESULT.csv``: any result CSV drawn in the project's figure style.

The columns a user names (full ``instance.variable`` names, or a bare variable name
that only one column ends with), one panel each; without names, a TORA closed loop
gets q1..q3 against their nominals and Q1, and any other CSV its first four columns.
The active slot, when the CSV has it, shades every panel.  CSVs of ``fmpy simulate``
on our FMUs (bare names, no instance) are read the same way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..protocol import MasterError
from .constants import UNITS

__all__ = ["default_panels", "plot_result"]

FORMATS = (".png", ".pdf")
MAX_DEFAULT_PANELS = 4


def _resolve(columns: Sequence[str], name: str) -> str:
    """A column by its full name, or by the variable name only one column ends with."""
    if name in columns:
        return name
    matches = [column for column in columns if column.rsplit(".", 1)[-1] == name]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise MasterError(f"--columns {name}: ambiguous, matches {', '.join(matches)}")
    raise MasterError(f"--columns {name}: no such column (the CSV has {', '.join(columns[:12])}"
                      f"{', ...' if len(columns) > 12 else ''})")


def default_panels(columns: Sequence[str]) -> list[list[str]]:
    """A TORA run: [q_i, qN_i] for each axis and [Q1]; else the first data columns."""
    def find(name: str) -> str | None:
        try:
            return _resolve(columns, name)
        except MasterError:
            return None

    panels = []
    for axis in UNITS:
        measured, nominal = find(f"q{axis}"), find(f"qN{axis}")
        if measured:
            panels.append([c for c in (nominal, measured) if c])
    torque = find("Q1")
    if torque:
        panels.append([torque])
    if panels:
        return panels
    data = [c for c in columns if c != "time"][:MAX_DEFAULT_PANELS]
    return [[c] for c in data]


def _unit(column: str) -> str:
    name = column.rsplit(".", 1)[-1]
    for axis, unit in UNITS.items():
        if name in (f"q{axis}", f"qN{axis}"):
            return unit
    return "N m" if name == "Q1" else ""


def plot_result(csv: Path, columns: Sequence[str] = (), out: Path | None = None) -> Path:
    """Draw ``csv`` into ``out`` (.png or .pdf; default: the CSV's name with .png)."""
    import pandas as pd

    from .style import COLUMN_WIDTH, envelope, limit_with_marks, new_figure, outside_legend, save, shade_slots

    csv = Path(csv)
    if not csv.is_file():
        raise MasterError(f"{csv}: no such file")
    out = Path(out) if out is not None else csv.with_suffix(".png")
    if out.suffix.lower() not in FORMATS:
        raise MasterError(f"--out {out}: choose a .png or .pdf file")
    try:
        frame = pd.read_csv(csv)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise MasterError(f"{csv}: not a result CSV ({' '.join(str(error).split())})") from None
    names = list(frame.columns)
    if not names or names[0] != "time":
        raise MasterError(f"{csv}: not a result CSV (its first column must be 'time')")
    panels = [[_resolve(names, name)] for name in columns] if columns else default_panels(names)
    if not panels:
        raise MasterError(f"{csv}: no data column to draw")
    data = {}
    for column in {c for panel in panels for c in panel}:
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
        if np.isnan(values).all():
            raise MasterError(f"{csv}: column {column} has no numbers")
        data[column] = values
    time = pd.to_numeric(frame["time"], errors="coerce").to_numpy(dtype=float)
    slot = next((c for c in names if c.rsplit(".", 1)[-1] == "active_axis"), None)
    figure, axes = new_figure(len(panels), 1.2 * len(panels) + 0.9)
    figure.set_size_inches(COLUMN_WIDTH, 1.2 * len(panels) + 0.9)
    figure.subplots_adjust(left=0.18, right=0.97, top=0.92, bottom=0.12 + 0.2 / len(panels), hspace=0.45)
    for ax, panel in zip(axes, panels):
        if slot is not None:
            shade_slots(ax, time, frame[slot].to_numpy(dtype=float).astype(int))
        for column in panel:
            dashed = column.rsplit(".", 1)[-1].startswith("qN")
            ax.plot(*envelope(time, data[column]), lw=0.9 if dashed else 0.7, ls="--" if dashed else "-",
                    label=column)
        unit = _unit(panel[-1])
        limit_with_marks([ax], [[data[c] for c in panel]], [time], unit)
        ax.set_ylabel(f"[{unit}]" if unit else "value")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle(csv.name, fontsize=7)
    outside_legend(figure, axes)
    return save(figure, out.with_suffix(""), formats=(out.suffix.lower()[1:],))[0]
