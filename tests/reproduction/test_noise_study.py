"""The robustness study of ``tora-cosim reproduce --robustness``
(orchestrator/tora/noise_study.py): a bad sigma refused in one line, and a short study
on a Dask scheduler started here on loopback, with the all-native sensed loop; the full
grid (30 s, nine sigmas, three seeds) runs only in the command (the claim's arithmetic:
tests/unit/test_noise_claim.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.tora.noise_study import REMEDIES, robustness_study
from orchestrator.tora.sensed import NATIVE_SENSED_SYSTEM_FILE
from tests.helpers import loopback_dask_client


def test_bad_sigmas_are_refused_in_one_line():
    completed = subprocess.run([sys.executable, "-m", "orchestrator.tora.cli", "reproduce", "--robustness",
                                "--noise-sigmas", "0.1,-1"], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "--noise-sigmas 0.1,-1" in lines[0] and "-1" in lines[0], completed.stderr


@pytest.fixture(scope="module")
def client():
    """A Dask scheduler and two worker processes on loopback, stopped after the module."""
    with loopback_dask_client() as dask_client:
        yield dask_client


def test_a_short_study_on_dask_writes_the_claim_the_figures_and_the_rows(built, client, tmp_path):
    result = robustness_study(tmp_path, system=built / NATIVE_SENSED_SYSTEM_FILE, sigmas=[0.01, 1.0], seeds=2,
                              stop_time=6.0, remedies=["Ac_over_4"], client=client)
    folder = tmp_path / "robustness"
    rows = pd.read_csv(folder / "noise_study.csv")
    assert len(rows) == 2 * 2 * 2 * 2 + 2 * 2 and set(rows["status"]) == {"ok"}
    assert set(rows["remedy"]) == {"none", "Ac_over_4"} and set(rows["seed"]) == {0, 1}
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
    for name in ("noise_tracking.png", "noise_tracking.pdf", "noise_remedies.png", "noise_ac_map.png", "summary.md"):
        assert (folder / name).stat().st_size > 1000, name
    summary = (folder / "summary.md").read_text()
    assert "Ac_over_4" in summary and REMEDIES["Ac_over_4"][0] in summary
    # the remedy is relative to what the runs start with: here the FMU's Ac, read from the system
    assert metrics["remedies"]["Ac_over_4"]["settings"] == {"controller.Ac1": -0.1875, "controller.Ac2": -0.5,
                                                             "controller.Ac3": -0.5}
    assert "controller.Ac1 = -0.1875" in summary
    assert not (folder / "INCOMPLETE").exists()


def test_a_diverging_remedy_run_logs_no_saturation_warning(built, caplog):
    """Its rows show the divergence; the FMU log stays quiet below errors (the core's FMU
    logger, orchestrator.fmu_slave, which the study once named by an old name and missed)."""
    import logging

    from orchestrator.tora.noise_study import noise_parameters, remedy_settings, study_point
    from orchestrator.tora.provenance import resolved_parameters
    from orchestrator.tora.scenarios import scenario_named

    system = built / NATIVE_SENSED_SYSTEM_FILE
    base = dict(scenario_named("near-consistent").overrides)
    parameters = {**base, **noise_parameters("measured", 0.01),
                  **remedy_settings("low_pass_matched", resolved_parameters(system, base)), "controller.adaptive": True}
    with caplog.at_level(logging.WARNING):
        row = study_point({"remedy": "low_pass_matched", "response": "measured", "mode": "adaptive", "sigma": 0.01,
                           "seed": 0, "system": str(system), "stop_time": 6.0, "step_size": 0.001,
                           "parameters": parameters})
    assert row["status"] == "ok" and row["rms_q1"] > 1.0, row  # it diverged
    assert not [r for r in caplog.records if "saturated" in r.getMessage()], caplog.text
