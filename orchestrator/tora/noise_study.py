"""``tora-cosim reproduce --robustness``: SSGFPT under sensor noise, on Dask.

The paper measures the response SSGFPT adapts on (the realized acceleration)
perfectly.  This study puts the sensor FMU between plant and controller (the
all-native sensed loop, orchestrator/tora/sensed.py) and sweeps the noise on the
measured response, sigma log-spaced over 1e-3 .. 10 rad/s², in the `near-consistent`
scenario (30 s), both modes, several sensor seeds per point, for two ways of measuring
the response:

* ``measured``: the accelerometer, Gaussian noise sigma on ddq1..ddq3;
* ``velocity``: the controller's backward difference of the measured velocity
  (``controller.acc_from_velocity``), noise sigma h/sqrt(2) on dq1..dq3, which gives
  the differenced acceleration the same standard deviation sigma (its samples are
  correlated from one cycle to the next).

Then the remedies a control engineer would try (:data:`REMEDIES`), adaptive runs of
the ``measured`` response over the same grid (the non-adaptive runs do not depend on
them: a non-adaptive controller reads no acceleration and has no Ac, tau_NA or pairing).
The remedies that divide every axis's Ac (:data:`AC_DIVISORS`) give, with the runs
without a remedy, the sigma x Ac map (noise_figures.py: ``noise_ac_map``).

Per run: per axis the largest |e_i| at the end of its slots and the whole-run RMS of
e_i (orchestrator/tora/metrics.py), of the plant's true coordinates.  The claim
``noise_tolerance`` (:func:`noise_claim`) and the figures (noise_figures.py) are made
from those rows; docs/reproduction.md says how to read them.
"""

from __future__ import annotations

import math
import time as clock
from pathlib import Path
from typing import Callable, Mapping, Sequence

from ..protocol import MasterError
from .claims import TEN
from .constants import AXES, DEFAULT_STEP_SIZE, MODE_PARAMETER, MODES
from .incomplete import incomplete_until_done, write_whole
from .scenarios import scenario_named
from .style import FORMATS
from .system import resolve_system

__all__ = [
    "DEFAULT_SEEDS", "DEFAULT_SIGMAS", "REMEDIES", "RESPONSES", "STUDY_SCENARIO", "STUDY_STOP_TIME",
    "AC_DIVISORS", "noise_claim", "noise_parameters", "remedy_settings", "robustness_study", "robustness_study_and_report",
    "sigma_list", "study_point",
]

STUDY_SCENARIO = "near-consistent"
STUDY_STOP_TIME = 30.0
#: Two points per decade from 1e-3 to 10 rad/s² (0.01 and 1, the issue's two checks, among them).
DEFAULT_SIGMAS = tuple(10.0 ** (k / 2) for k in range(-6, 3))
DEFAULT_SEEDS = 3
OUT_FOLDER = "robustness"
#: How the controller gets its response: name -> what it is.
RESPONSES = {
    "measured": "measured acceleration (noise sigma on ddq1..3)",
    "velocity": "backward difference of the measured velocity (noise sigma h/sqrt(2) on dq1..3)",
}
#: The remedies' sensor low-pass, in communication steps: its lag, which the matched
#: remedy adds to the controller's response_delay.
LOW_PASS_STEPS = 2
#: The remedies that divide every axis's Ac by a number: name -> that number (the sigma x
#: Ac map's rows, with 1 for the runs without a remedy).
AC_DIVISORS = {f"Ac_over_{divisor}": divisor for divisor in (2, 4, 10, 20)}
#: One remedy's settings from the values its runs start with (instance -> parameter -> value).
Settings = Callable[[Mapping[str, Mapping[str, object]]], dict[str, object]]


def _divided_ac(divisor: int) -> Settings:
    return lambda start: {f"controller.Ac{axis}": start["controller"][f"Ac{axis}"] / divisor for axis in AXES}


def _low_pass(matched: bool) -> Settings:
    def settings(start):
        low_pass = {f"sensor.tau_ddq{axis}": LOW_PASS_STEPS * DEFAULT_STEP_SIZE for axis in AXES}
        if matched:
            low_pass["controller.response_delay"] = int(start["controller"]["response_delay"]) + LOW_PASS_STEPS
        return low_pass
    return settings


#: Remedies, tried on the ``measured`` response: name -> (what it is, its settings).  Each
#: is relative to the values the study's runs start with (the system's, the scenario's
#: and the user's), never to the FMUs' defaults.
REMEDIES: dict[str, tuple[str, Settings]] = {
    "low_pass_matched": (f"sensor low-pass tau = {LOW_PASS_STEPS} steps on ddq1..3, controller.response_delay "
                         f"+ {LOW_PASS_STEPS} (its lag)", _low_pass(matched=True)),
    "low_pass": (f"sensor low-pass tau = {LOW_PASS_STEPS} steps on ddq1..3, response_delay unchanged",
                 _low_pass(matched=False)),
    **{name: (f"Ac of every axis / {divisor}", _divided_ac(divisor)) for name, divisor in AC_DIVISORS.items()},
    "longer_tau_na": ("tau_NA x 10", lambda start: {"controller.tau_na": start["controller"]["tau_na"] * 10}),
}
BASELINE = "none"


def remedy_settings(remedy: str, start: Mapping[str, Mapping[str, object]]) -> dict[str, object]:
    """The settings of one remedy ("instance.parameter" -> value) for runs that start with
    ``start`` (instance -> parameter -> value, orchestrator.tora.provenance.resolved_parameters)."""
    return REMEDIES[remedy][1](start)


def sigma_list(text: str) -> list[float]:
    """'--noise-sigmas 0.001,0.01,1' -> the floats (each > 0)."""
    from ..literals import parse_real

    values = [parse_real(part.strip(), f"--noise-sigmas {text}") for part in text.split(",")]
    bad = [v for v in values if not (math.isfinite(v) and v > 0.0)]
    if bad:
        raise MasterError(f"--noise-sigmas {text}: {bad[0]!r} is not a positive number")
    return values


def noise_parameters(response: str, sigma: float, step_size: float = DEFAULT_STEP_SIZE) -> dict[str, object]:
    """The sensor (and controller) settings of one response at one acceleration-equivalent sigma."""
    if response == "measured":
        return {f"sensor.sigma_ddq{axis}": sigma for axis in AXES}
    if response == "velocity":
        return {"controller.acc_from_velocity": True,
                **{f"sensor.sigma_dq{axis}": sigma * step_size / math.sqrt(2.0) for axis in AXES}}
    raise MasterError(f"unknown response {response!r}: choose one of {', '.join(RESPONSES)}")


def study_point(task: Mapping[str, object]) -> dict:
    """One run (on a worker): per axis the largest slot-end |e| and the whole-run RMS; never raises."""
    import logging

    from ..fmu_slave import LOG as FMU_LOG
    from .api import simulate
    from .metrics import axis_metrics, cycle_table
    from .sweep.worker import one_line

    began = clock.perf_counter()
    row: dict[str, object] = {key: task[key] for key in ("remedy", "response", "mode", "sigma", "seed")}
    # A diverging run (a remedy that destabilizes the loop) would print the controller's
    # saturation warning once per run; its rows show the divergence.
    quiet = FMU_LOG
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        frame = simulate(Path(str(task["system"])), stop_time=task["stop_time"], step_size=task["step_size"],
                         parameters=task["parameters"])
        table = cycle_table(frame)
        for axis in AXES:
            metrics = axis_metrics(table, axis)
            row[f"end_q{axis}"] = metrics["max_slot_end_error"]
            row[f"rms_q{axis}"] = metrics["rms_whole_run"]
        row["status"] = "ok"
    except Exception as error:  # a failed run is a gap in the curve, not an abort
        row["status"] = f"failed: {one_line(error)}"
    finally:
        quiet.setLevel(level)
    row["wall_time"] = clock.perf_counter() - began
    return row


def study_tasks(system: Path, sigmas: Sequence[float], seeds: int, stop_time: float,
                base: Mapping[str, object], remedies: Mapping[str, Mapping[str, object]]) -> list[dict]:
    """Every run: both responses x both modes x sigma x seed, then each remedy's adaptive
    runs (``remedies``: name -> its settings)."""
    tasks = []

    def add(remedy: str, response: str, mode: str, extra: Mapping[str, object]) -> None:
        for sigma in sigmas:
            for seed in range(seeds):
                parameters = {**base, **noise_parameters(response, sigma), **extra, "sensor.seed": seed,
                              MODE_PARAMETER: MODES[mode]}
                tasks.append({"remedy": remedy, "response": response, "mode": mode, "sigma": sigma, "seed": seed,
                              "system": str(system), "stop_time": stop_time, "step_size": DEFAULT_STEP_SIZE,
                              "parameters": parameters})

    for response in RESPONSES:
        for mode in MODES:
            add(BASELINE, response, mode, {})
    for remedy, settings in remedies.items():
        add(remedy, "measured", "adaptive", settings)
    return tasks


# -- the claim ----------------------------------------------------------------------------------------
def _curves(frame, remedy: str, response: str):
    """Per sigma: the worst-seed slot-end ratio (non-adaptive / adaptive) per axis and the
    median-over-seeds whole-run RMS of both modes per axis."""
    import numpy as np

    ok = frame[frame["status"] == "ok"]
    reference = ok[(ok["remedy"] == BASELINE) & (ok["response"] == response) & (ok["mode"] == "non_adaptive")]
    adaptive = ok[(ok["remedy"] == remedy) & (ok["response"] == response) & (ok["mode"] == "adaptive")]
    paired = reference.merge(adaptive, on=["sigma", "seed"], suffixes=("_na", "_ad"))
    curves = {}
    for sigma, rows in paired.groupby("sigma"):
        point = {}
        for axis in AXES:
            ratio = rows[f"end_q{axis}_na"] / rows[f"end_q{axis}_ad"]
            point[f"q{axis}"] = {
                "slot_end_ratio_worst_seed": float(ratio.min()),
                "rms_non_adaptive_median": float(np.median(rows[f"rms_q{axis}_na"])),
                "rms_adaptive_median": float(np.median(rows[f"rms_q{axis}_ad"])),
                "seeds": int(len(rows)),
            }
        curves[float(sigma)] = point
    return curves


def _tolerance(curves: dict) -> dict:
    """The largest sigma up to which (at every sigma of the grid up to it) every axis keeps
    the >= 10x slot-end advantage for every seed, and the smallest sigma at which the
    adaptive whole-run RMS (median over seeds) exceeds the non-adaptive one, per axis and on any."""
    sigmas = sorted(curves)
    tolerance = lost = None
    for sigma in sigmas:
        if all(curves[sigma][f"q{axis}"]["slot_end_ratio_worst_seed"] >= TEN for axis in AXES):
            tolerance = sigma
        else:
            lost = sigma  # the true threshold lies between tolerance and this
            break
    interpolated = tolerance
    if tolerance is not None and lost is not None:
        # log-log between the two grid points, on the smallest ratio over the axes
        low, high = (min(curves[s][f"q{axis}"]["slot_end_ratio_worst_seed"] for axis in AXES)
                     for s in (tolerance, lost))
        if high > 0 and low > high:
            share = (math.log(low) - math.log(TEN)) / (math.log(low) - math.log(high))
            interpolated = math.exp(math.log(tolerance) + share * (math.log(lost) - math.log(tolerance)))
    worse = {}
    for axis in AXES:
        name = f"q{axis}"
        worse[name] = next((s for s in sigmas if curves[s][name]["rms_adaptive_median"]
                            > curves[s][name]["rms_non_adaptive_median"]), None)
    found = [value for value in worse.values() if value is not None]
    return {"tolerance_sigma": tolerance, "advantage_lost_sigma": lost, "tolerance_sigma_interpolated": interpolated,
            "worse_sigma": min(found) if found else None,
            "worse_sigma_per_axis": worse}


def _at(curves: dict, sigma: float) -> dict | None:
    """The curve point at the grid sigma closest to ``sigma`` (within 1 %), else None."""
    close = [s for s in curves if abs(s - sigma) <= 0.01 * sigma]
    return curves[close[0]] if close else None


def _tolerance_text(sigma: float | None, bottom: float) -> str:
    """A tolerance sigma as text (None: not even at the grid's smallest sigma)."""
    return f"{sigma:.3g} rad/s²" if sigma is not None else f"below {bottom:.3g} rad/s² (not even there)"


def _worse_text(sigma: float | None, top: float) -> str:
    """A worse-from sigma as text (None: at no sigma up to the grid's largest)."""
    return f"{sigma:.3g} rad/s²" if sigma is not None else f"no sigma up to {top:.3g} rad/s²"


def noise_claim(frame, sigmas: Sequence[float]) -> dict:
    """The claim ``noise_tolerance``, measured on the study's rows (a DataFrame of :func:`study_point` rows)."""
    top, bottom = max(sigmas), min(sigmas)
    measured = {}
    for response in RESPONSES:
        curves = _curves(frame, BASELINE, response)
        measured[response] = {**_tolerance(curves), "curve": {f"{s:.6g}": c for s, c in curves.items()}}
    remedies = {}
    for remedy in sorted(set(frame["remedy"]) - {BASELINE}, key=list(REMEDIES).index):
        curves = _curves(frame, remedy, "measured")
        remedies[remedy] = {"description": REMEDIES[remedy][0], **_tolerance(curves),
                            "curve": {f"{s:.6g}": c for s, c in curves.items()}}
    expectations = []
    low, high = _at(_curves(frame, BASELINE, "measured"), 0.01), _at(_curves(frame, BASELINE, "measured"), 1.0)
    if low is not None:
        ratios = {axis: low[axis]["slot_end_ratio_worst_seed"] for axis in ("q1", "q2")}
        expectations.append({"check": "sigma = 0.01 rad/s²: adaptive slot-end errors >= 10x smaller on q1 and q2 "
                                      "(every seed)", "measured": ratios,
                             "holds": all(r >= TEN for r in ratios.values())})
    if high is not None:
        q1 = high["q1"]
        expectations.append({"check": "sigma = 1 rad/s²: adaptive whole-run RMS q1 worse than non-adaptive "
                                      "(issue: about 0.194 vs 0.125 rad)",
                             "measured": {"adaptive": q1["rms_adaptive_median"],
                                          "non_adaptive": q1["rms_non_adaptive_median"]},
                             "holds": q1["rms_adaptive_median"] > q1["rms_non_adaptive_median"]})
    best = _best_remedy(remedies, measured["measured"])
    def kept(result: dict) -> str:
        text = _tolerance_text(result["tolerance_sigma"], bottom)
        between = result["tolerance_sigma_interpolated"]
        return text + (f" (about {between:.2g})" if between not in (None, result["tolerance_sigma"]) else "")

    base = measured["measured"]
    summary = (f"measured acceleration: >= {TEN:g}x up to {kept(base)}, worse than none from "
               f"{_worse_text(base['worse_sigma'], top)}; velocity difference: >= {TEN:g}x up to "
               f"{kept(measured['velocity'])}, worse from {_worse_text(measured['velocity']['worse_sigma'], top)}")
    if best is not None:
        summary += (f"; best remedy {best}: >= {TEN:g}x up to {kept(remedies[best])}, worse from "
                    f"{_worse_text(remedies[best]['worse_sigma'], top)}")
    return {
        "id": "noise_tolerance",
        "text": ("SSGFPT adapts on the measured response; the paper measures it perfectly. How much noise on it "
                 "does the adaptation tolerate?"),
        "criterion": (f"over sigma on the grid {bottom:g}..{top:g} rad/s² (acceleration-equivalent), "
                      f"`tolerance_sigma` is the largest sigma up to which, at every grid sigma, every axis's largest "
                      f"slot-end |e| is >= {TEN:g}x smaller with adaptivity than without for every seed "
                      "(`tolerance_sigma_interpolated`: log-log between it and the next grid sigma, on the "
                      "smallest ratio over the axes; it ranks the remedies); "
                      "`worse_sigma` the smallest sigma at which the adaptive whole-run RMS (median over seeds) "
                      "exceeds the non-adaptive one on some axis. Holds when the issue's two expectations hold "
                      "(`expectations`)"),
        "measured": {"responses": measured, "remedies": remedies, "best_remedy": best,
                     "expectations": expectations},
        "summary": summary,
        "holds": bool(expectations) and all(e["holds"] for e in expectations),
    }


def _best_remedy(remedies: dict, baseline: dict) -> str | None:
    """The remedy with the largest tolerance sigma (interpolated between the grid points
    where the advantage is kept and lost), ties broken by the later worse_sigma; None if
    none does better than no remedy."""
    def key(result: dict):
        return (result["tolerance_sigma_interpolated"] or 0.0, result["worse_sigma"] or math.inf)

    if not remedies:
        return None
    best = max(remedies, key=lambda name: key(remedies[name]))
    return best if key(remedies[best]) > key(baseline) else None


# -- the study --------------------------------------------------------------------------------------
def robustness_study(
    out_dir: Path = Path("results"),
    *,
    system: Path | str | None = None,
    sigmas: Sequence[float] = DEFAULT_SIGMAS,
    seeds: int = DEFAULT_SEEDS,
    stop_time: float | None = None,
    scenario: str = STUDY_SCENARIO,
    parameters: Mapping[str, object] | None = None,
    remedies: Sequence[str] | None = None,
    workers: int | None = None,
    client=None,
) -> dict:
    """Run the study on Dask and write out_dir/robustness/: noise_study.csv, metrics.json,
    summary.md and the figures; returns the rows, the claim and the files."""
    import json

    import pandas as pd

    from .provenance import provenance, resolved_parameters
    from .sweep.cluster import Cluster

    system = resolve_system("sensed-native" if system is None else system).resolve()
    sigmas = sorted(float(s) for s in sigmas)
    if not sigmas or any(not (math.isfinite(s) and s > 0.0) for s in sigmas):
        raise MasterError("--robustness: every sigma must be a positive number")
    if seeds < 1:
        raise MasterError(f"--robustness seeds: {seeds} must be >= 1")
    chosen = list(REMEDIES) if remedies is None else list(remedies)
    unknown = [name for name in chosen if name not in REMEDIES]
    if unknown:
        raise MasterError(f"unknown remedy {unknown[0]!r}: choose from {', '.join(REMEDIES)}")
    stop = STUDY_STOP_TIME if stop_time is None else stop_time
    base = {**scenario_named(scenario).overrides, **(parameters or {})}
    start = resolved_parameters(system, base)
    settings = {name: remedy_settings(name, start) for name in chosen}
    tasks = study_tasks(system, sigmas, seeds, stop, base, settings)
    folder = Path(out_dir) / OUT_FOLDER
    stems = ("noise_tracking", "noise_remedies", "noise_ac_map")
    stale = [folder / name for name in ("noise_study.csv", "metrics.json", "summary.md")]
    stale += [folder / f"{stem}.{extension}" for stem in stems for extension in FORMATS]
    began = clock.perf_counter()
    with incomplete_until_done(folder, stale, "tora-cosim reproduce --robustness",
                               "running the study's co-simulations") as stage:
        cluster = Cluster(client, None, workers)
        try:
            rows = cluster.client.gather(cluster.client.map(study_point, tasks, pure=False))
        finally:
            cluster.close()
        frame = pd.DataFrame(rows)
        frame.to_csv(folder / "noise_study.csv", index=False)
        stage.doing = "measuring the claim and drawing the figures"
        claim = noise_claim(frame, sigmas)
        from .noise_figures import draw_study, study_markdown

        files = draw_study(frame, folder, AC_DIVISORS)
        wall = clock.perf_counter() - began
        metrics = {
            "claims": [claim],
            "runs": {"total": len(frame), "failed": int((frame["status"] != "ok").sum()), "seeds": seeds,
                     "sigmas": sigmas, "wall_time_s": wall},
            "responses": RESPONSES,
            "remedies": {name: {"description": REMEDIES[name][0], "settings": settings[name]} for name in chosen},
            "provenance": provenance(system, scenario=scenario, step_size=DEFAULT_STEP_SIZE, stop_time=stop,
                                     algorithm="gauss-seidel", parameters=base),
            "figures": [str(path) for path in files],
        }
        (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        write_whole(folder / "summary.md", study_markdown(claim, metrics, scenario, stop))
    return {"rows": frame, "claim": claim, "files": files, "folder": folder, "wall_time": wall}


def robustness_study_and_report(out_dir: Path, **options) -> str:
    """The CLI's text: the claim's summary and where the files are."""
    result = robustness_study(out_dir, **options)
    frame, claim, folder = result["rows"], result["claim"], result["folder"]
    failed = int((frame["status"] != "ok").sum())
    verdict = "holds" if claim["holds"] else "does not hold"
    return "\n".join([
        f"robustness study: {len(frame)} runs ({failed} failed) in {result['wall_time']:.1f} s",
        f"noise_tolerance {verdict}: {claim['summary']}",
        *[f"  {path}" for path in [folder / "summary.md", folder / "metrics.json", folder / "noise_study.csv",
                                   *result["files"]]],
    ])
