"""The robustness study of ``tora-cosim reproduce --robustness``
(orchestrator/tora/noise_study.py): the claim's arithmetic on made-up rows, and a
short study on a Dask scheduler started here on loopback, with the all-native
sensed loop; the full grid (30 s, nine sigmas, three seeds) runs only in the command."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.tora.noise_study import REMEDIES, noise_claim, noise_parameters, robustness_study, sigma_list
from orchestrator.tora.sensed import NATIVE_SENSED_SYSTEM_FILE

SIGMAS = [0.001, 0.01, 0.1, 1.0]


def made_up_rows(adaptive_end, adaptive_rms, remedy="none", response="measured", seeds=2):
    """Rows of the study: non-adaptive slot-end 0.1 and RMS 0.1 on every axis; the adaptive
    values per sigma as given (seed s multiplies them by 1 + s/10)."""
    rows = []
    for mode in ("non_adaptive", "adaptive"):
        if remedy != "none" and mode == "non_adaptive":
            continue
        for sigma, end, rms in zip(SIGMAS, adaptive_end, adaptive_rms):
            for seed in range(seeds):
                scale = 1.0 + seed / 10 if mode == "adaptive" else 1.0
                row = {"remedy": remedy, "response": response, "mode": mode, "sigma": sigma, "seed": seed,
                       "status": "ok"}
                for axis in (1, 2, 3):
                    row[f"end_q{axis}"] = (end if mode == "adaptive" else 0.1) * scale
                    row[f"rms_q{axis}"] = (rms if mode == "adaptive" else 0.1) * scale
                rows.append(row)
    return rows


def test_the_claim_finds_the_tolerance_and_where_adaptive_becomes_worse():
    rows = []
    for response in ("measured", "velocity"):
        # ratio 0.1 / (0.005 * 1.1) = 18 at 1e-3 and 1e-2, 0.1 / (0.0095 * 1.1) = 9.6 (< 10 for seed 1) at 0.1
        rows += made_up_rows([0.005, 0.005, 0.0095, 0.2], [0.01, 0.02, 0.099, 0.3], response=response)
    rows += made_up_rows([0.001, 0.001, 0.001, 0.001], [0.01, 0.01, 0.01, 0.01], remedy="smaller_Ac")
    claim = noise_claim(pd.DataFrame(rows), SIGMAS)
    measured = claim["measured"]["responses"]["measured"]
    assert measured["tolerance_sigma"] == 0.01 and measured["advantage_lost_sigma"] == 0.1
    # 18.2x at 0.01, 9.57x at 0.1: the crossing of 10x is just below 0.1
    assert 0.08 < measured["tolerance_sigma_interpolated"] < 0.1
    # the median of 0.099 and 0.1089 exceeds 0.1 at sigma 0.1: worse from there
    assert measured["worse_sigma"] == 0.1 and measured["worse_sigma_per_axis"]["q2"] == 0.1
    remedy = claim["measured"]["remedies"]["smaller_Ac"]
    assert remedy["tolerance_sigma"] == remedy["tolerance_sigma_interpolated"] == 1.0 and remedy["worse_sigma"] is None
    assert claim["measured"]["best_remedy"] == "smaller_Ac"
    assert claim["holds"]  # 18x at 0.01; 0.3 > 0.1 at 1
    assert claim["id"] == "noise_tolerance" and "criterion" in claim and "0.01 rad/s²" in claim["summary"]


def test_an_advantage_lost_at_the_smallest_sigma_and_a_failed_expectation_are_said():
    rows = []
    for response in ("measured", "velocity"):
        rows += made_up_rows([0.05, 0.05, 0.05, 0.05], [0.01, 0.01, 0.01, 0.01], response=response)
    claim = noise_claim(pd.DataFrame(rows), SIGMAS)
    measured = claim["measured"]["responses"]["measured"]
    assert measured["tolerance_sigma"] is None and measured["advantage_lost_sigma"] == 0.001
    assert measured["worse_sigma"] is None
    assert not claim["holds"] and [e["holds"] for e in claim["measured"]["expectations"]] == [False, False]
    assert "below 0.001" in claim["summary"] and "no sigma up to 1" in claim["summary"]


def test_the_velocity_response_gets_the_same_acceleration_equivalent_sigma():
    velocity = noise_parameters("velocity", 1.0, 0.001)
    assert velocity["controller.acc_from_velocity"] is True
    assert velocity["sensor.sigma_dq2"] == pytest.approx(0.001 / math.sqrt(2))  # (dq_k - dq_k-1)/h: sigma 1
    assert noise_parameters("measured", 0.5) == {"sensor.sigma_ddq1": 0.5, "sensor.sigma_ddq2": 0.5,
                                                 "sensor.sigma_ddq3": 0.5}
    assert sigma_list("0.001, 1") == [0.001, 1.0]


def test_bad_sigmas_are_refused_in_one_line():
    completed = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "reproduce", "--robustness",
                                "--noise-sigmas", "0.1,-1"], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "--noise-sigmas 0.1,-1" in lines[0] and "-1" in lines[0], completed.stderr


@pytest.fixture(scope="module")
def client():
    """A Dask scheduler and two worker processes on loopback, stopped after the module."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    dask_client = Client(cluster, timeout="30s")
    try:
        yield dask_client
    finally:
        dask_client.close(timeout=30)
        cluster.close(timeout=30)


def test_a_short_study_on_dask_writes_the_claim_the_figures_and_the_rows(built, client, tmp_path):
    result = robustness_study(tmp_path, system=built / NATIVE_SENSED_SYSTEM_FILE, sigmas=[0.01, 1.0], seeds=2,
                              stop_time=6.0, remedies=["smaller_Ac"], client=client)
    folder = tmp_path / "robustness"
    rows = pd.read_csv(folder / "noise_study.csv")
    assert len(rows) == 2 * 2 * 2 * 2 + 2 * 2 and set(rows["status"]) == {"ok"}
    assert set(rows["remedy"]) == {"none", "smaller_Ac"} and set(rows["seed"]) == {0, 1}
    # the seeds differ (noise), non-adaptive runs of the measured response do not (no acceleration read)
    noisy = rows[(rows["mode"] == "adaptive") & (rows["remedy"] == "none") & (rows["sigma"] == 1.0)]
    assert noisy.groupby("response")["rms_q1"].nunique().min() == 2
    plain = rows[(rows["mode"] == "non_adaptive") & (rows["response"] == "measured")]
    assert plain["rms_q1"].nunique() == 1
    metrics = json.loads((folder / "metrics.json").read_text())
    claim = metrics["claims"][0]
    assert claim["id"] == "noise_tolerance" and claim == json.loads(json.dumps(result["claim"]))
    # the two expectations already hold over 6 s
    assert claim["holds"], claim["measured"]["expectations"]
    assert claim["measured"]["responses"]["measured"]["tolerance_sigma"] == 0.01
    provenance = metrics["provenance"]
    assert provenance["scenario"] == "near-consistent" and provenance["stop_time"] == 6.0
    assert [fmu["model"] for fmu in provenance["fmus"]] == ["SsgfptControllerNative", "ToraPlantNative",
                                                            "ToraSensorNative"]
    for name in ("noise_tracking.png", "noise_tracking.pdf", "noise_remedies.png", "summary.md"):
        assert (folder / name).stat().st_size > 1000, name
    summary = (folder / "summary.md").read_text()
    assert "smaller_Ac" in summary and REMEDIES["smaller_Ac"][0] in summary
    assert not (folder / "INCOMPLETE").exists()
