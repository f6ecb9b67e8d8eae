"""The paper's experiment end to end, and regression checks that can fail."""

import json

import pandas as pd
import pytest

from orchestrator.api import simulate
from orchestrator.check import check_result
from orchestrator.tora.cli import main
from orchestrator.tora.reference_check import default_references


@pytest.fixture(scope="module")
def reproduced(reproduction):
    """The default scenario of the session's reproduction (the committed references are its runs)."""
    out, results = reproduction
    return out / "independent", results["independent"]


def test_reproduce_writes_every_artifact(reproduced):
    out, metrics = reproduced
    for name in ("non_adaptive.csv", "adaptive.csv", "metrics.json"):
        assert (out / name).exists(), name
    figures = sorted(p.name for p in out.glob("fig*.png"))
    assert [name[:5] for name in figures] == [f"fig{number:02d}" for number in range(1, 16)]
    assert all((out / f).stat().st_size > 20_000 for f in figures)
    assert json.loads((out / "metrics.json").read_text())["modes"].keys() == {"non_adaptive", "adaptive"}
    assert "| adaptive | q2 |" in (out.parent / "summary.md").read_text()


def test_adaptive_run_tracks_far_better_in_its_own_slots(reproduced):
    """The paper's result: slot-end errors at least 20x smaller for q1 and q2."""
    _, metrics = reproduced
    modes = metrics["modes"]
    for axis in ("q1", "q2"):
        assert modes["non_adaptive"]["axes"][axis]["max_slot_end_error"] > 20 * modes["adaptive"]["axes"][axis]["max_slot_end_error"]
    for axis in ("q1", "q2", "q3"):
        adaptive, model_only = (modes[m]["axes"][axis]["acceleration_median_abs"] for m in ("adaptive", "non_adaptive"))
        assert adaptive * 20 < model_only  # the realized acceleration follows the desired one


def test_both_runs_cover_thirty_seconds_at_one_millisecond(reproduced):
    out, _ = reproduced
    for mode in ("non_adaptive", "adaptive"):
        frame = pd.read_csv(out / f"{mode}.csv")
        assert len(frame) == 30001 and frame["time"].iloc[-1] == pytest.approx(30.0)


def test_an_unperturbed_rerun_passes_the_committed_references(reproduced):
    out, _ = reproduced
    for mode in ("adaptive", "non_adaptive"):
        for reference, instance in default_references(out / f"{mode}.csv"):
            report = check_result(out / f"{mode}.csv", reference, instance)
            assert report.passed, report.describe()


@pytest.mark.parametrize("perturbation", ["plant.m=2.02", "controller.Lambda=4.1"])
def test_a_perturbed_run_fails_the_check(system_file, tmp_path, capsys, perturbation):
    out = tmp_path / "perturbed.csv"
    name, value = perturbation.split("=")
    simulate(system_file, stop_time=30.0, parameters={name: value}, output=out, record=False)
    assert main(["check", str(out)]) == 1
    text = capsys.readouterr().out
    assert "check FAILED" in text and "worst signal" in text
