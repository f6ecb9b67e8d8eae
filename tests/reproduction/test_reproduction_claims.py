"""The claims of metrics.json follow from the CSVs: every figure and every `holds`
recomputed here with plain numpy from the rows (not from orchestrator.tora.metrics)."""

import hashlib
import io
import json
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pandas as pd
import pytest

from orchestrator.tora.scenarios import SCENARIOS

TEN = 10.0  # "an order of magnitude", the criteria's stated factor


def _cycles(path):
    """Row k's plant columns with row k+1's controller columns (docs/design.md)."""
    frame = pd.read_csv(path)
    rows = {}
    for axis in (1, 2, 3):
        rows[f"e{axis}"] = frame[f"controller.qN{axis}"].to_numpy()[1:] - frame[f"plant.q{axis}"].to_numpy()[:-1]
        rows[f"realized{axis}"] = frame[f"plant.ddq{axis}"].to_numpy()[1:]
    rows["axis"] = frame["controller.active_axis"].to_numpy()[1:]
    rows["on"] = frame["controller.adaptivity_on"].to_numpy()[1:] == 1
    rows["desired"] = frame["controller.ddq_des"].to_numpy()[1:]
    rows["Q1"] = frame["controller.Q1"].to_numpy()[1:]
    return rows


def _slot_end_max(rows, axis):
    own = rows["axis"] == axis
    last = own & ~np.append(own[1:], False)
    return float(np.max(np.abs(rows[f"e{axis}"][last])))


def _recomputed(folder):
    runs = {mode: _cycles(folder / f"{mode}.csv") for mode in ("non_adaptive", "adaptive")}
    na, ad = runs["non_adaptive"], runs["adaptive"]
    holds = {}
    holds["own_slot_tracking"] = all(_slot_end_max(na, a) >= TEN * _slot_end_max(ad, a) for a in (1, 2, 3))
    rms = {mode: [float(np.sqrt(np.mean(runs[mode][f"e{a}"] ** 2))) for a in (1, 2, 3)] for mode in runs}
    holds["vicinity"] = all(x < y for x, y in zip(rms["adaptive"], rms["non_adaptive"]))
    peak = {mode: float(np.max(np.abs(runs[mode]["Q1"]))) for mode in runs}
    torque_rms = {mode: float(np.sqrt(np.mean(runs[mode]["Q1"] ** 2))) for mode in runs}
    ratios = [peak["adaptive"] / peak["non_adaptive"], torque_rms["adaptive"] / torque_rms["non_adaptive"]]
    holds["torque_same_order"] = all(1 / TEN <= r <= TEN for r in ratios)
    medians = {}
    for axis in (1, 2, 3):
        steps = (ad["axis"] == axis) & ad["on"]
        medians[axis] = [float(np.median(np.abs(run[f"realized{axis}"][steps] - run["desired"][steps])))
                         for run in (na, ad)]
    holds["acceleration_realized"] = all(n >= TEN * a for n, a in medians.values())
    return holds, rms, peak, medians


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_every_claim_and_its_verdict_follow_from_the_csvs(reproduction, scenario):
    out, results = reproduction
    folder = out / scenario
    stored = json.loads((folder / "metrics.json").read_text())
    holds, rms, peak, medians = _recomputed(folder)
    claims = {claim["id"]: claim for claim in stored["claims"]}
    assert set(claims) >= {"own_slot_tracking", "vicinity", "torque_same_order", "acceleration_realized"}
    for claim_id, verdict in holds.items():
        claim = claims[claim_id]
        assert claim["holds"] is verdict, claim_id
        assert claim["text"] and claim["criterion"] and claim["measured"]
    for index, axis in enumerate(("q1", "q2", "q3")):
        measured = claims["vicinity"]["measured"][axis]
        assert measured["adaptive"] == pytest.approx(rms["adaptive"][index], rel=1e-12)
        assert measured["non_adaptive"] == pytest.approx(rms["non_adaptive"][index], rel=1e-12)
        assert claims["acceleration_realized"]["measured"][axis]["adaptive"] == pytest.approx(
            medians[index + 1][1], rel=1e-12)
    assert claims["torque_same_order"]["measured"]["peak_abs_Q1"]["adaptive"] == pytest.approx(peak["adaptive"])


def test_the_scenarios_show_what_the_docs_say(reproduction):
    """independent: converges in its slots (q1, q2) but is no nearer overall;
    near-consistent: rotation keeps every axis near (about 5x smaller RMS)."""
    out, _ = reproduction
    independent, _, _, _ = _recomputed(out / "independent")
    near, rms, _, _ = _recomputed(out / "near-consistent")
    assert not independent["vicinity"] and near["vicinity"]
    assert all(n > 3 * a for a, n in zip(rms["adaptive"], rms["non_adaptive"]))
    assert near["own_slot_tracking"] and near["acceleration_realized"] and near["torque_same_order"]


def test_summary_opens_with_the_claims_table_and_explains_failures(reproduction):
    out, results = reproduction
    text = (out / "summary.md").read_text()
    table = text[text.index("| claim |"):]
    assert text.index("| claim |") < text.index("| mode | axis |")
    assert "| claim | independent | near-consistent |" in table
    for claim in ("own_slot_tracking", "vicinity", "torque_same_order", "acceleration_realized"):
        assert f"| `{claim}` |" in table
    assert "`vicinity` does not hold in `independent`" in text and "Why:" in text
    assert "rad/s²" in text and "N m" in text  # units on accelerations and torques
    assert "peak abs Q1" in text and "slot-end error max" in text


def test_provenance_names_the_fmus_inside_the_system_file(reproduction, system_file):
    out, _ = reproduction
    expected = {}
    with zipfile.ZipFile(system_file) as ssp:
        for name in ssp.namelist():
            if name.endswith(".fmu"):
                data = ssp.read(name)
                with zipfile.ZipFile(io.BytesIO(data)) as fmu:
                    root = ET.fromstring(fmu.read("modelDescription.xml"))
                expected[root.get("modelName")] = (root.get("guid"), hashlib.sha256(data).hexdigest())
    for scenario in SCENARIOS:
        provenance = json.loads((out / scenario / "metrics.json").read_text())["provenance"]
        assert {f["model"]: (f["guid"], f["sha256"]) for f in provenance["fmus"]} == expected
        assert provenance["scenario"] == scenario and provenance["algorithm"] == "gauss-seidel"
        assert provenance["step_size"] == 0.001 and provenance["stop_time"] == 30.0
        versions = provenance["versions"]
        assert all(versions[name] for name in ("tora-cosim", "python", "fmpy", "pythonfmu", "numpy"))
        assert set(provenance["parameters"]) >= set(SCENARIOS[scenario].overrides)

