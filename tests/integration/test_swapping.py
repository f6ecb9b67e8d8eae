"""Swapping a block for a third-party FMU: other names, no accelerations, edited SSP."""

import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.api import simulate
from orchestrator.master import MasterError
from orchestrator.tora.cli import main
from tests.helpers import default_nominal, kinematic_law, pythonfmu_build
from tests.paths import DATA, ROOT

STOP = 6.0
POSITIONS = {"q1": "beam_angle", "q2": "dial_angle", "q3": "cart_position",
             "dq1": "beam_rate", "dq2": "dial_rate", "dq3": "cart_speed"}
ACCELERATIONS = {"ddq1": "beam_acc", "ddq2": "dial_acc", "ddq3": "cart_acc"}


def build_third_party_plant(out: Path, with_accelerations: bool) -> Path:
    """Plain `pythonfmu build` of tests/data/cart_beam_dial_slave.py (not our build code)."""
    return pythonfmu_build(
        DATA / "cart_beam_dial_slave.py",
        out,
        project_files=[(ROOT / "fmus" / "ToraPlant" / "toraplant_physics.py", "cbd_dynamics.py")],
        replacements={"WITH_ACCELERATIONS = True": f"WITH_ACCELERATIONS = {with_accelerations}"},
        module="cart_beam_dial_slave" if with_accelerations else "cart_beam_dial_noacc_slave",
    )


@pytest.fixture(scope="module")
def renamed_plant(tmp_path_factory):
    return build_third_party_plant(tmp_path_factory.mktemp("renamed"), with_accelerations=True)


@pytest.fixture(scope="module")
def plant_without_accelerations(tmp_path_factory):
    return build_third_party_plant(tmp_path_factory.mktemp("noacc"), with_accelerations=False)


def mapping(signals):
    return [f"plant.{theirs}=controller.{ours}" for ours, theirs in signals.items()] + ["controller.Q1=plant.torque_beam"]


def assert_same_loop(ours, theirs, signals):
    """Same physics, integrated by the same RK 4(5) code (theirs on absolute time, ours
    on each step's own clock, hence rounding-level differences)."""
    for name, other in signals.items():
        assert np.max(np.abs(ours[f"plant.{name}"].to_numpy() - theirs[f"plant.{other}"].to_numpy())) < 1e-9, name
    assert np.max(np.abs(ours["controller.Q1"].to_numpy() - theirs["controller.Q1"].to_numpy())) < 1e-7


@pytest.fixture(scope="module")
def reference_loop(system_file):
    return simulate(system_file, stop_time=STOP)


def test_swapped_plant_with_other_names_gives_the_same_closed_loop(system_file, renamed_plant, reference_loop):
    theirs = simulate(system_file, stop_time=STOP, replace={"plant": renamed_plant},
                      connect=mapping(POSITIONS | ACCELERATIONS))
    assert_same_loop(reference_loop, theirs, POSITIONS | ACCELERATIONS)


def test_swap_from_the_command_line(system_file, renamed_plant, tmp_path):
    arguments = ["run", "--system", str(system_file), "--stop-time", "0.5", "--plant", str(renamed_plant),
                 "--output", str(tmp_path / "swap.csv")]
    for pair in mapping(POSITIONS | ACCELERATIONS):
        arguments += ["--connect", pair]
    assert main(arguments) == 0
    assert '"plant.beam_angle"' in (tmp_path / "swap.csv").read_text().splitlines()[0]


def test_hand_edited_ssp_with_the_third_party_plant(system_file, renamed_plant, reference_loop, tmp_path):
    """The general way: the SSD edited as text, the FMU put into the archive."""
    with zipfile.ZipFile(system_file) as archive:
        ssd = archive.read("SystemStructure.ssd").decode()
        controller = archive.read("resources/SsgfptController.fmu")
    head, plant, tail = ssd.partition('<ssd:Component name="plant"')
    plant, end, tail = tail.partition("</ssd:Component>")
    plant = plant.replace('source="resources/ToraPlant.fmu"', 'source="resources/CartBeamDial.fmu"')
    plant = plant.replace('<ssd:Connector name="Q1" kind="input">', '<ssd:Connector name="torque_beam" kind="input">')
    for ours, theirs in (POSITIONS | ACCELERATIONS).items():
        plant = plant.replace(f'<ssd:Connector name="{ours}" kind="output">', f'<ssd:Connector name="{theirs}" kind="output">')
        tail = tail.replace(f'startElement="plant" startConnector="{ours}"', f'startElement="plant" startConnector="{theirs}"')
    tail = tail.replace('endElement="plant" endConnector="Q1"', 'endElement="plant" endConnector="torque_beam"')
    ssd = head + '<ssd:Component name="plant"' + plant + end + tail
    assert "ToraPlant.fmu" not in ssd and 'startConnector="q1"' not in ssd
    edited = tmp_path / "Edited.ssp"
    with zipfile.ZipFile(edited, "w") as archive:
        archive.writestr("SystemStructure.ssd", ssd)
        archive.writestr("resources/SsgfptController.fmu", controller)
        archive.write(renamed_plant, "resources/CartBeamDial.fmu")
    theirs = simulate(edited, stop_time=STOP)
    assert_same_loop(reference_loop, theirs, POSITIONS | ACCELERATIONS)


def test_plant_without_accelerations_and_response_from_velocity(system_file, plant_without_accelerations):
    """acc_from_velocity: the controller differentiates the velocity; ddq inputs stay unconnected."""
    ours = simulate(system_file, stop_time=STOP, parameters={"controller.acc_from_velocity": "true"})
    theirs = simulate(
        system_file, stop_time=STOP, replace={"plant": plant_without_accelerations}, connect=mapping(POSITIONS),
        unconnected=["controller.ddq1", "controller.ddq2", "controller.ddq3"],
        parameters={"controller.acc_from_velocity": "true"},
    )
    assert_same_loop(ours, theirs, POSITIONS)
    assert "plant.beam_acc" not in theirs.columns
    # It still adapts: the q1 error at the end of the first q1 slot follows eq. (8b)
    # from the end of the τ_NA window, within the band of a factor 3 that
    # test_closed_loop derives for the iteration's lag (the model alone ends at 0.15 rad).
    start, end_of_slot = 5, 1999

    def error(k):
        qN, dqN = default_nominal(1, theirs["time"].iloc[k])
        return qN - theirs["plant.beam_angle"].iloc[k], dqN - theirs["plant.beam_rate"].iloc[k]

    predicted = kinematic_law(*error(start), 0.001 * (end_of_slot - start), lam=4.0)  # Table 2: Λ = 4
    assert abs(predicted) / 3 < abs(error(end_of_slot)[0]) < 3 * abs(predicted)


def test_unmapped_connections_of_a_replacement_are_an_error(system_file, plant_without_accelerations):
    with pytest.raises(MasterError, match="do not fit the replacement FMU.*--unconnected"):
        simulate(system_file, stop_time=0.1, replace={"plant": plant_without_accelerations}, connect=mapping(POSITIONS))


def test_replacing_an_unknown_instance_is_refused(system_file, renamed_plant):
    with pytest.raises(MasterError, match="no such instance"):
        simulate(system_file, stop_time=0.1, replace={"motor": renamed_plant})
