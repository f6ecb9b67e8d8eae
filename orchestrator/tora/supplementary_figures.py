"""Figures beyond the paper's Figs. 3-12: its Figs. 1-2 (the sigmoids g, h and the
map F with the FMU's own x*), zooms on the first cycles of slots, the q2 loop's
cycle-to-cycle alternation, and the controller's contraction estimate per slot."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .constants import ACCELERATION_UNITS, AXES
from .metrics import CycleTable, slot_starts
from .provenance import resolved_parameters
from .style import SLOT_COLOURS, limit_with_marks, new_figure, outside_legend, save

__all__ = ["EXTRA_FIGURES", "ssgfpt_functions", "theoretical_contraction", "write_extra_figure", "x_star_of_fmu"]

#: How much of a slot the zooms show [s] and how many cycles the alternation figure shows.
ZOOM_LENGTH = 0.1
ALTERNATION_CYCLES = 60
CONTRACTION_WINDOW = 0.3


def ssgfpt_functions(Kc: float, Dc: float, Jc: float):
    """g, h and F = h^-1 o g of eq. (3) as numpy functions (design.md section 2)."""
    half = 0.5 * (Kc + Jc)
    s = 1.0 + half

    def g(x):
        return np.tanh(x) - Kc

    def h(x):
        return s * np.tanh((x - Dc) / s) - half

    def F(x):
        return Dc + s * np.arctanh((np.tanh(x) - Kc + half) / s)

    def F_prime(x):
        return (1.0 - np.tanh(x) ** 2) / (1.0 - np.tanh((F(x) - Dc) / s) ** 2)

    return g, h, F, F_prime


def x_star_of_fmu(system: Path, parameters: Mapping[str, object] | None = None, instance: str = "controller"
                  ) -> float:
    """The calculated parameter x_star as the controller FMU of the system file
    computes it (fmpy, after initialization with the run's Kc, Dc, Jc)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from ..fmu_slave import extracted
    from ..ssp import load_ssp

    values = resolved_parameters(system, parameters)[instance]
    with load_ssp(Path(system)) as loaded:
        fmu_path = loaded.spec.component(instance).fmu
        description = read_model_description(str(fmu_path))
        references = {v.name: v.valueReference for v in description.modelVariables}
        fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(extracted(fmu_path)),
                        modelIdentifier=description.coSimulation.modelIdentifier, instanceName="x_star")
        fmu.instantiate()
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.setReal([references[name] for name in ("Kc", "Dc", "Jc")], [values[n] for n in ("Kc", "Dc", "Jc")])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            return float(fmu.getReal([references["x_star"]])[0])
        finally:
            fmu.terminate()
            fmu.freeInstance()


def theoretical_contraction(values: Mapping[str, dict], x_star: float) -> dict[int, float]:
    """dG/dr = 1 + F'(x*) Ac_j f'_j at q1 = 0 (design.md, convergence margin): f' is the
    approximate over the exact coefficient, m L^2 M/(m+M) for q1 and q2, M L for q3."""
    c, p = values["controller"], values["plant"]
    _, _, _, F_prime = ssgfpt_functions(c["Kc"], c["Dc"], c["Jc"])
    slope = float(F_prime(x_star))
    inertia = p["m"] * p["L"] ** 2 * p["M"] / (p["m"] + p["M"])
    inertia_a = c["m_a"] * c["L_a"] ** 2 * c["M_a"] / (c["m_a"] + c["M_a"])
    response = {1: inertia_a / inertia, 2: inertia_a / inertia, 3: c["M_a"] * c["L_a"] / (p["M"] * p["L"])}
    return {axis: 1.0 + slope * c[f"Ac{axis}"] * response[axis] for axis in AXES}


def _sigmoids(tables, out_dir: Path, system: Path, parameters) -> list[Path]:
    c = resolved_parameters(system, parameters)["controller"]
    g, h, _, _ = ssgfpt_functions(c["Kc"], c["Dc"], c["Jc"])
    x = np.linspace(-4.0, 5.0, 900)
    figure, (ax,) = new_figure(1, 2.6)
    figure.subplots_adjust(left=0.15, right=0.97, top=0.88, bottom=0.3)
    ax.plot(x, g(x), color="tab:blue", label="$g(x) = \\tanh x - K_c$")
    ax.plot(x, h(x), color="tab:red", label="$h(x) = s \\tanh((x - D_c)/s) - (K_c + J_c)/2$")
    for level, colour in ((-1 - c["Kc"], "tab:blue"), (1 - c["Kc"], "tab:blue"), (-1 - c["Kc"] - c["Jc"], "tab:red"),
                          (1.0, "tab:red")):
        ax.axhline(level, color=colour, lw=0.4, ls=":")
    ax.set_xlabel("x")
    ax.set_ylabel("g, h")
    ax.grid(True, lw=0.3, alpha=0.5)
    figure.suptitle(f"Fig. 1: the generating sigmoids (Kc = {c['Kc']:g}, Dc = {c['Dc']:g}, Jc = {c['Jc']:g}); "
                    "dotted: their ranges", fontsize=7)
    outside_legend(figure, [ax])
    return save(figure, out_dir / "fig01_sigmoids_g_and_h")


def _fixed_point(tables, out_dir: Path, system: Path, parameters) -> list[Path]:
    c = resolved_parameters(system, parameters)["controller"]
    _, _, F, F_prime = ssgfpt_functions(c["Kc"], c["Dc"], c["Jc"])
    x_star = x_star_of_fmu(system, parameters)
    x = np.linspace(-4.0, 5.0, 900)
    figure, (ax,) = new_figure(1, 2.6)
    figure.subplots_adjust(left=0.15, right=0.97, top=0.88, bottom=0.3)
    ax.plot(x, F(x), color="tab:purple", label="$F(x) = h^{-1}(g(x))$")
    ax.plot(x, x, color="0.5", lw=0.5, ls="--", label="$y = x$")
    ax.plot([x_star], [x_star], "o", ms=3, color="black",
            label=f"$x^*$ = {x_star:.6f} (FMU), $F'(x^*)$ = {float(F_prime(x_star)):.4f}")
    ax.set_xlabel("x")
    ax.set_ylabel("F(x)")
    ax.grid(True, lw=0.3, alpha=0.5)
    figure.suptitle("Fig. 2: the SSGFPT map F and its fixed point", fontsize=7)
    outside_legend(figure, [ax])
    return save(figure, out_dir / "fig02_ssgfpt_map_and_fixed_point")


def _first_slot_after_start(table: CycleTable, axis: int) -> int | None:
    """The first slot start of the axis after the first cycle (the plant is no longer at rest)."""
    starts = slot_starts(table.active_axis == axis)
    later = starts[starts > 0]
    return int(later[0]) if later.size else (int(starts[0]) if starts.size else None)


def _slot_starts(tables, out_dir: Path, system: Path, parameters) -> list[Path]:
    adaptive, plain = tables["adaptive"], tables["non_adaptive"]
    step = float(np.median(np.diff(adaptive.time))) if adaptive.time.size > 1 else 1e-3
    figure, axes = new_figure(3, 5.4, sharex=False)
    figure.subplots_adjust(left=0.17, right=0.97, top=0.93, bottom=0.15, hspace=0.6)
    for ax, axis in zip(axes, AXES):
        start = _first_slot_after_start(adaptive, axis)
        if start is None:
            ax.set_title(f"q{axis}: no slot in this run", loc="left")
            continue
        stop = min(adaptive.time.size, start + int(round(ZOOM_LENGTH / step)))
        window = slice(max(0, start - 5), stop)
        time = adaptive.time[window]
        off = (~adaptive.adaptivity_on[window]) & (adaptive.active_axis[window] == axis)
        if off.any():
            ax.axvspan(time[off][0], time[off][-1] + step, color=SLOT_COLOURS[axis], lw=0, zorder=0,
                       label="adaptivity off ($\\tau_{NA}$ window)")
        desired = adaptive.ddq_des[window]
        deformed = adaptive.ddq_deformed[window] if adaptive.ddq_deformed is not None else np.full(time.size, np.nan)
        own = adaptive.active_axis[window] == axis
        desired = np.where(own, desired, np.nan)
        deformed = np.where(own, deformed, np.nan)
        realized = adaptive.realized[axis][window]
        baseline = plain.realized[axis][window]
        ax.plot(time, baseline, color="0.6", lw=0.6, ls="--", label="realized, non-adaptive")
        ax.plot(time, desired, color="black", lw=0.8, label="desired $\\ddot q^{Des}$")
        ax.plot(time, deformed, color="tab:blue", lw=0.6, marker=".", ms=1.5, label="deformed $r_k$")
        ax.plot(time, realized, color="tab:red", lw=0.6, marker=".", ms=1.5, label="realized (adaptive)")
        limit_with_marks([ax], [[desired, deformed, realized, baseline]], [time], ACCELERATION_UNITS[axis])
        ax.set_title(f"q{axis} slot from t = {adaptive.time[start]:g} s", loc="left")
        ax.set_ylabel(f"[{ACCELERATION_UNITS[axis]}]")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle("First cycles of a slot: desired, deformed and realized acceleration", fontsize=7)
    outside_legend(figure, axes)
    return save(figure, out_dir / "fig13_slot_starts_zoom")


def _alternation(tables, out_dir: Path, system: Path, parameters) -> list[Path]:
    adaptive = tables["adaptive"]
    axis = 2
    start = _first_slot_after_start(adaptive, axis)
    figure, axes = new_figure(2, 3.6)
    figure.subplots_adjust(left=0.19, right=0.97, top=0.87, bottom=0.2, hspace=0.5)
    if start is not None and adaptive.ddq_deformed is not None:
        on = np.flatnonzero(adaptive.adaptivity_on[start:] & (adaptive.active_axis[start:] == axis))
        first = start + (int(on[0]) if on.size else 0)
        window = slice(first, min(adaptive.time.size, first + ALTERNATION_CYCLES))
        time = adaptive.time[window]
        mismatch = adaptive.realized[axis][window] - adaptive.ddq_des[window]
        change = np.diff(adaptive.ddq_deformed[first - 1:window.stop])
        axes[0].plot(time, mismatch, color="tab:purple", marker="o", ms=1.8, lw=0.5,
                     label="realized - desired $\\ddot q_2$")
        axes[0].axhline(0.0, color="0.6", lw=0.4)
        axes[0].set_ylabel(f"[{ACCELERATION_UNITS[axis]}]")
        axes[0].set_yscale("symlog", linthresh=1e-3)
        axes[1].plot(time, change, color="tab:blue", marker="o", ms=1.8, lw=0.5, label="$r_k - r_{k-1}$")
        axes[1].axhline(0.0, color="0.6", lw=0.4)
        axes[1].set_ylabel(f"[{ACCELERATION_UNITS[axis]}]")
        axes[1].set_yscale("symlog", linthresh=1e-4)
        axes[0].set_title(f"q2 slot from t = {adaptive.time[start]:g} s, first adaptive cycles (symlog)", loc="left")
        axes[1].set_title("change of the deformed input per cycle (symlog)", loc="left")
    for ax in axes:
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle("The q2 loop alternates from cycle to cycle (dG/dr near -1)", fontsize=7)
    outside_legend(figure, axes)
    return save(figure, out_dir / "fig14_q2_alternation")


def _contraction(tables, out_dir: Path, system: Path, parameters) -> list[Path]:
    adaptive = tables["adaptive"]
    values = resolved_parameters(system, parameters)
    theory = theoretical_contraction(values, x_star_of_fmu(system, parameters))
    step = float(np.median(np.diff(adaptive.time))) if adaptive.time.size > 1 else 1e-3
    figure, axes = new_figure(3, 5.0, sharex=True)
    figure.subplots_adjust(left=0.17, right=0.97, top=0.93, bottom=0.15, hspace=0.5)
    for ax, axis in zip(axes, AXES):
        if adaptive.contraction is None:
            ax.set_title("no contraction column in this result", loc="left")
            continue
        series, times = [], []
        starts = slot_starts(adaptive.active_axis == axis)
        for number, start in enumerate(starts):
            stop = min(adaptive.time.size, start + int(round(CONTRACTION_WINDOW / step)))
            estimate = adaptive.contraction[start:stop]
            given = (estimate != 0.0) & (adaptive.active_axis[start:stop] == axis)
            time_in_slot = adaptive.time[start:stop] - adaptive.time[start]
            shown = np.where(given, estimate, np.nan)
            ax.plot(time_in_slot, shown, ls="none", marker=".", ms=1.2, alpha=0.8,
                    color=matplotlib_colour(number), label="_slot")
            series.append(shown)
            times.append(time_in_slot)
        ax.axhline(theory[axis], color="black", lw=0.7, ls="--",
                   label="theory $1 + F'(x^*) A_c f'$ at $q_1 = 0$")
        for level in (-1.0, 1.0):
            ax.axhline(level, color="tab:red", lw=0.4, ls=":")
        if series:
            padded = [np.concatenate([s, np.full(max(0, len(times[0]) - len(s)), np.nan)])[:len(times[0])]
                      for s in series]
            limit_with_marks([ax], [padded], [times[0]], "", bounds=(-1.6, 1.6))
        ax.set_title(f"q{axis}: {len(starts)} slots overlaid, theory {theory[axis]:+.3f}", loc="left")
        ax.set_ylabel("contraction")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[-1].set_xlabel("time in slot [s]")
    figure.suptitle("Contraction estimate per slot (dotted: ±1, the stability limit)", fontsize=7)
    outside_legend(figure, axes)
    return save(figure, out_dir / "fig15_contraction_per_slot")


def matplotlib_colour(number: int) -> str:
    return f"C{number % 10}"


EXTRA_FIGURES = {
    "fig01_sigmoids_g_and_h": _sigmoids,
    "fig02_ssgfpt_map_and_fixed_point": _fixed_point,
    "fig13_slot_starts_zoom": _slot_starts,
    "fig14_q2_alternation": _alternation,
    "fig15_contraction_per_slot": _contraction,
}


def write_extra_figure(stem: str, tables: Mapping[str, CycleTable], out_dir: Path, system: Path,
                       parameters: Mapping[str, object]) -> list[Path]:
    """Draw one of EXTRA_FIGURES into out_dir (PDF and PNG)."""
    return EXTRA_FIGURES[stem](tables, Path(out_dir), Path(system), parameters)
