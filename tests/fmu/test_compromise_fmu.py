"""CompromiseController.fmu in the closed loop: swapped in for SsgfptController with no
connection changes, against an independent closed loop, against the figures of an
independent implementation, with its state saved and restored; and the comparison."""

import json
import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from orchestrator.api import open_execution, prepared_system, simulate
from orchestrator.fmu_slave import FmuRefused, FmuSlave
from orchestrator.protocol import MasterError, StepFailed
from orchestrator.tora.cli import main
from orchestrator.tora.comparison import VARIANTS, compare, compromise_fmu
from orchestrator.tora.metrics import tracking_rms
from orchestrator.tora.scenarios import OVERRIDES as SCENARIO_OVERRIDES
from tests import oracle_compromise
from tests.helpers import restore_serialized, serialized_states

MODEL = "CompromiseController"
#: Whole-run RMS error [q1 rad, q2 rad, q3 m] of the compromise controller, 30 s,
#: default parameters, measured with an independent implementation of the closed loop
#: (the figures quoted by the task that asked for this controller).  Their target was
#: linearized from rest (q2 = -q1, q3 = -mL q1/(m+M) with the plant's exact m, L, M);
#: ours is the exact minimum with the approximate model's coupling, which moves the
#: figures by up to 2 % (docs/design.md, "The compromise controller").
INDEPENDENT_FIGURES = {
    ("independent", False): (0.212, 0.174, 0.075),
    ("near-consistent", False): (0.118, 0.084, 0.024),
    ("near-consistent", True): (0.019, 0.017, 0.0035),
}
#: "To within a few percent"; the adaptive figures are given to two digits.
TOLERANCE = {False: 0.03, True: 0.05}


@pytest.fixture(scope="module")
def compromise(built):
    return built / f"{MODEL}.fmu"


def _run(system_file, compromise, stop_time, parameters, **options):
    return simulate(system_file, stop_time=stop_time, replace={"controller": compromise}, parameters=parameters,
                    **options)


def test_fmu_validates_and_has_the_time_sharing_controllers_interface(built, compromise):
    assert validate_fmu(str(compromise)) == []
    ours = {v.name: v for v in read_model_description(str(compromise)).modelVariables}
    theirs = {v.name: v for v in read_model_description(str(built / "SsgfptController.fmu")).modelVariables}
    inputs = {name for name, v in theirs.items() if v.causality == "input"}
    assert {name for name, v in ours.items() if v.causality == "input"} == inputs
    shared_outputs = {"Q1", "active_axis", "adaptivity_on", "qN1", "qN2", "qN3", "ddq_des", "ddq_deformed"}
    assert {name for name, v in ours.items() if v.causality == "output"} == shared_outputs | {"q1_target"}
    for name in ("Lambda", "Kc", "Ac1", "tau_na", "adaptive", "M_a", "g_a", "response_delay", "Q1_max", "qN2_omega"):
        assert ours[name].causality == "parameter" and ours[name].start == theirs[name].start, name
    for name, unit in (("w1", "1/rad2"), ("w2", "1/rad2"), ("w3", "1/m2")):
        assert ours[name].causality == "parameter" and ours[name].variability == "tunable"
        assert ours[name].unit == unit  # the cost w1 e1² + w2 e2² + w3 e3² is dimensionless
    assert ours["q1_target"].unit == "rad" and ours["ddq_des"].unit == "rad/s2"
    cs = read_model_description(str(compromise)).coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    with zipfile.ZipFile(compromise) as archive:
        names = archive.namelist()
    assert "resources/compromisecontroller_law/compromise.py" in names
    with zipfile.ZipFile(built / "SsgfptController.fmu") as archive:
        tops = {n.split("/")[1] for n in archive.namelist() if n.startswith("resources/")}
    assert not {n.split("/")[1] for n in names if n.startswith("resources/")} & tops - {"slavemodule.txt"}


def test_swapped_in_from_the_command_line_with_no_connection_changes(system_file, compromise, tmp_path):
    output = tmp_path / "compromise.csv"
    assert main(["run", "--system", str(system_file), "--controller", str(compromise), "--stop-time", "0.2",
                 "--no-progress", "--output", str(output)]) == 0
    header = output.read_text().splitlines()[0]
    assert '"controller.q1_target"' in header and '"plant.q1"' in header


CASES = {
    # from a moving state (non-zero momenta), other weights, SSGFPT on
    "off rest, weighted, adaptive": ("gauss-seidel", {
        **SCENARIO_OVERRIDES["near-consistent"], "controller.w1": 0.5, "controller.w3": 3.0,
        "plant.q1_0": 0.1, "plant.dq2_0": 0.2, "plant.dq3_0": 0.05}),
    "jacobi, delay-aware, adaptive": ("jacobi", {"controller.response_delay": 1}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_closed_loop_equals_an_independent_closed_loop(system_file, compromise, case):
    algorithm, overrides = CASES[case]
    stop = 1.5
    ours = _run(system_file, compromise, stop, overrides, algorithm=algorithm)
    reference = oracle_compromise.simulate(overrides, stop, algorithm=algorithm)
    assert np.array_equal(ours["time"].to_numpy(), reference["time"])
    for name in ("plant.q1", "plant.q2", "plant.q3"):
        assert np.max(np.abs(ours[name].to_numpy() - reference[name])) < 1e-7, name
    assert np.max(np.abs(ours["controller.q1_target"].to_numpy() - reference["controller.q1_target"])) < 1e-8
    # the reference differentiates its target numerically (error ~1e-7 rad/s2)
    assert np.max(np.abs(ours["controller.Q1"].to_numpy() - reference["controller.Q1"])) < 1e-4
    assert np.array_equal(ours["controller.adaptivity_on"].to_numpy(), reference["controller.adaptivity_on"])
    assert reference["controller.adaptivity_on"].any()


@pytest.fixture(scope="module")
def whole_runs(system_file, compromise):
    """The 30 s runs the figures are about, once each."""
    return {
        (scenario, adaptive): tracking_rms(_run(system_file, compromise, 30.0,
                                                {**SCENARIO_OVERRIDES[scenario], "controller.adaptive": adaptive}))
        for scenario, adaptive in INDEPENDENT_FIGURES
    }


@pytest.mark.parametrize("scenario, adaptive", list(INDEPENDENT_FIGURES))
def test_whole_run_errors_match_the_independent_figures(whole_runs, scenario, adaptive):
    measured = whole_runs[(scenario, adaptive)]
    for axis, expected in zip((1, 2, 3), INDEPENDENT_FIGURES[(scenario, adaptive)]):
        assert measured[axis] == pytest.approx(expected, rel=TOLERANCE[adaptive]), (axis, measured)


def test_ssgfpt_on_the_target_lowers_every_whole_run_error_in_near_consistent(whole_runs):
    adaptive, non_adaptive = whole_runs[("near-consistent", True)], whole_runs[("near-consistent", False)]
    for axis in (1, 2, 3):
        assert adaptive[axis] < non_adaptive[axis], axis


def test_saved_state_restores_exactly_and_survives_serialization(system_file, compromise):
    class Rows:
        def __init__(self):
            self.rows = {}

        def started(self, columns, types, time, values, total_steps):
            pass

        def stepped(self, step, time, values):
            self.rows.setdefault(step, []).append(values.copy())

        def finished(self, error):
            pass

    rows = Rows()
    with prepared_system(system_file, stop_time=1.0, replace={"controller": compromise},
                         parameters={"controller.response_delay": 2}) as p:
        with open_execution(p.components, p.connections, p.start_values, start_time=0.0, stop_time=1.0,
                            step_size=0.001, observers=[rows]) as execution:
            execution.initialize()
            execution.run_until(500)
            saved = execution.checkpoint()
            blobs, values = serialized_states(execution)
            execution.run_until(700)
            execution.restore(saved)
            execution.run_until(700)
            execution.release(saved)
            restore_serialized(execution, blobs, values, 500)
            execution.run_until(700)
    for step in range(501, 701):
        first, second, third = rows.rows[step]
        assert np.array_equal(first, second) and np.array_equal(first, third), step
    assert not np.array_equal(rows.rows[501][0], rows.rows[700][0])


@pytest.mark.parametrize(
    "parameters, message",
    [
        ({"controller.w2": -1.0}, r"fmi2Fatal: w2 = -1.0: must be >= 0"),
        ({"controller.w1": 0.0, "controller.w2": 0.0}, r"w1 \+ w2 must be > 0"),
        ({"controller.slot1": 1.0}, r"controller.slot1: no such variable in CompromiseController.fmu"),
    ],
)
def test_bad_values_are_refused_with_one_line(system_file, compromise, parameters, message):
    with pytest.raises(MasterError, match=message):
        _run(system_file, compromise, 0.01, parameters)


def test_comparison_writes_the_table_figures_and_claim(built, tmp_path):
    result = compare("near-consistent", tmp_path / "near", stop_time=3.0, system_dir=built)
    assert list(result["controllers"]) == [variant.key for variant in VARIANTS]
    for data in result["controllers"].values():
        assert set(data["axes"]) == {"q1", "q2", "q3"} and data["peak_abs_Q1"] > 0
    ts = result["controllers"]["time_sharing_ssgfpt"]["axes"]
    co = result["controllers"]["compromise_non_adaptive"]["axes"]
    claim = result["claim"]
    assert claim["holds"] == all(ts[a]["rms_whole_run"] < co[a]["rms_whole_run"] for a in ("q1", "q2", "q3"))
    assert claim["measured"]["rms_whole_run"]["compromise_ssgfpt"]["q3"] == \
        result["controllers"]["compromise_ssgfpt"]["axes"]["q3"]["rms_whole_run"]
    # slot ends apply to the time-sharing schedule: q1's first slot ends at cycle 1999
    assert ts["q1"]["max_error_at_slot_ends"] < 0.01 < co["q1"]["max_error_at_slot_ends"]
    written = {path.name for path in (tmp_path / "near").iterdir()}
    assert {f"{variant.key}.csv" for variant in VARIANTS} | {"comparison.json", "comparison.md"} <= written
    assert {"comparison_errors.png", "comparison_positions.png", "comparison_torque.png"} <= written
    assert json.loads((tmp_path / "near" / "comparison.json").read_text())["claim"]["id"] == claim["id"]
    assert claim["summary"] in (tmp_path / "near" / "comparison.md").read_text()
    with pytest.raises(MasterError, match="scenario 'paper': unknown"):
        compare("paper", tmp_path / "other", stop_time=1.0, system_dir=built)
    # runs made already (by reproduce) are read, not repeated: the same figures
    reused = compare("near-consistent", tmp_path / "again", stop_time=3.0, system_dir=built, existing_runs={
        key: tmp_path / "near" / f"{key}.csv" for key in ("time_sharing_non_adaptive", "time_sharing_ssgfpt")})
    assert json.dumps(reused["controllers"]) == json.dumps(result["controllers"])  # NaN: no q3 slot yet
    assert not (tmp_path / "again" / "time_sharing_ssgfpt.csv").exists()


def test_the_compromise_fmu_is_built_where_it_is_missing(tmp_path):
    path = compromise_fmu(tmp_path)
    assert path == tmp_path / f"{MODEL}.fmu" and validate_fmu(str(path)) == []


def _initialized(fmu, values):
    slave = FmuSlave(fmu, "controller")
    slave.bind(np.zeros(len(slave.output_names)), [])
    slave.setup(0.0, 10.0)
    slave.set_start_values(values)
    slave.enter_initialization()
    slave.exit_initialization()
    return slave


def test_during_the_run_tunables_are_checked_fixed_ones_and_bad_measurements_refused(compromise):
    slave = _initialized(compromise, {})
    slave.set_values({"w3": 2.0})  # in range: taken over
    with pytest.raises(FmuRefused, match=r"setting w1 = -1.0 returned fmi2Fatal: w1 = -1.0: must be >= 0"):
        slave.set_values({"w1": -1.0})
    slave.free()
    slave = _initialized(compromise, {})
    with pytest.raises(FmuRefused, match="qN1_amp is a fixed parameter"):
        slave.set_values({"qN1_amp": 0.2})
    slave.free()
    slave = _initialized(compromise, {"ddq1": math.inf})
    with pytest.raises(StepFailed, match=r"controller returned fmi2Error at t = 0.*input ddq1 = inf"):
        slave.do_step(0.0, 0.001)
    slave.free()
