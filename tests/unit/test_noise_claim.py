"""The claim of ``tora-cosim reproduce --robustness`` (orchestrator/tora/noise_study.py)
on made-up rows, and the noise each response gets (the study itself:
tests/reproduction/test_noise_study.py)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from orchestrator.tora.noise_study import noise_claim, noise_parameters, sigma_list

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
    rows += made_up_rows([0.001, 0.001, 0.001, 0.001], [0.01, 0.01, 0.01, 0.01], remedy="Ac_over_4")
    claim = noise_claim(pd.DataFrame(rows), SIGMAS)
    measured = claim["measured"]["responses"]["measured"]
    assert measured["tolerance_sigma"] == 0.01 and measured["advantage_lost_sigma"] == 0.1
    # 18.2x at 0.01, 9.57x at 0.1: the crossing of 10x is just below 0.1
    assert 0.08 < measured["tolerance_sigma_interpolated"] < 0.1
    # the median of 0.099 and 0.1089 exceeds 0.1 at sigma 0.1: worse from there
    assert measured["worse_sigma"] == 0.1 and measured["worse_sigma_per_axis"]["q2"] == 0.1
    remedy = claim["measured"]["remedies"]["Ac_over_4"]
    assert remedy["tolerance_sigma"] == remedy["tolerance_sigma_interpolated"] == 1.0 and remedy["worse_sigma"] is None
    assert claim["measured"]["best_remedy"] == "Ac_over_4"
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


def test_each_remedy_is_relative_to_the_values_the_runs_start_with():
    """Not to the FMUs' defaults: a user's Ac, tau_NA and response_delay are scaled or raised."""
    from orchestrator.tora.noise_study import REMEDIES, remedy_settings

    start = {"controller": {"Ac1": -1.5, "Ac2": -3.0, "Ac3": -0.5, "tau_na": 0.02, "response_delay": 1},
             "sensor": {}, "plant": {}}
    assert remedy_settings("Ac_over_4", start) == {"controller.Ac1": -0.375, "controller.Ac2": -0.75,
                                                    "controller.Ac3": -0.125}
    assert remedy_settings("Ac_over_10", start) == {"controller.Ac1": -0.15, "controller.Ac2": -0.3,
                                                         "controller.Ac3": -0.05}
    assert remedy_settings("longer_tau_na", start) == {"controller.tau_na": 0.2}
    matched = remedy_settings("low_pass_matched", start)
    assert matched["controller.response_delay"] == 3 and matched["sensor.tau_ddq1"] == pytest.approx(0.002)
    assert "controller.response_delay" not in remedy_settings("low_pass", start)
    assert set(REMEDIES) == {"low_pass_matched", "low_pass", "Ac_over_2", "Ac_over_4", "Ac_over_10", "Ac_over_20",
                            "longer_tau_na"}


def test_the_ac_map_has_a_row_per_ac_divisor_and_the_worst_seed_and_axis_per_cell():
    from orchestrator.tora.noise_figures import ac_map

    rows = made_up_rows([0.005, 0.005, 0.0095, 0.2], [0.01, 0.02, 0.099, 0.3])
    rows += made_up_rows([0.001, 0.002, 0.004, 0.008], [0.01, 0.01, 0.05, 0.2], remedy="Ac_over_4")
    rows += made_up_rows([0.5] * 4, [0.5] * 4, remedy="low_pass")  # not an Ac remedy: no row
    frame = pd.DataFrame(rows)
    frame.loc[(frame["remedy"] == "Ac_over_4") & (frame["seed"] == 0) & (frame["sigma"] == 0.01), "end_q2"] = 0.05
    sigmas, divisors, ratio, rms = ac_map(frame, {"Ac_over_2": 2, "Ac_over_4": 4})
    assert sigmas == SIGMAS and divisors == [1, 4] and ratio.shape == rms.shape == (2, 4)
    # worst seed (1: x 1.1) of the no-remedy row; q2 of seed 0 is the worst cell of the Ac / 4 row at 0.01
    assert ratio[0, 0] == pytest.approx(0.1 / (0.005 * 1.1)) and ratio[1, 1] == pytest.approx(0.1 / 0.05)
    assert ratio[1, 0] == pytest.approx(0.1 / (0.001 * 1.1))
    # median over the seeds (1.0 and 1.1) of adaptive / non-adaptive RMS
    assert rms[0, 3] == pytest.approx(0.3 * 1.05 / 0.1)
