"""The tiers stay true: tests/conftest.py sets a test's markers from its folder and
refuses a unit test that builds FMUs, a hand-set marker of another tier and a test
outside the tier folders (each a one-line reason that stops the collection).  The run's
temporary files stay inside pytest's folder, and a disk without room stops it at the start."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from tests.conftest import BUILDING_FIXTURES, TIERS, free_space_problem, tier_of, tier_problem
from tests.paths import ROOT

TESTS = ROOT / "tests"


def test_every_tier_folder_exists_and_only_those_hold_tests():
    assert {p.name for p in TESTS.iterdir() if p.is_dir() and any(p.glob("test_*.py"))} == set(TIERS)
    assert list(TESTS.glob("test_*.py")) == []


def test_the_tier_is_the_folder():
    assert tier_of(TESTS / "unit" / "test_schedule.py") == "unit"
    assert tier_of(TESTS / "fmu" / "test_fmus.py") == "fmu"
    assert tier_of(TESTS / "test_schedule.py") is None
    assert tier_of(TESTS / "data" / "test_x.py") is None


def test_a_unit_test_that_uses_a_building_fixture_is_refused_in_one_line():
    for fixture in BUILDING_FIXTURES:
        problem = tier_problem(TESTS / "unit" / "test_x.py", "tests/unit/test_x.py::test_y", {fixture, "tmp_path"}, set())
        assert problem is not None and "\n" not in problem and fixture in problem and "tests/fmu" in problem
        assert tier_problem(TESTS / "integration" / "test_x.py", "n", {fixture}, {"integration"}) is None
    assert tier_problem(TESTS / "unit" / "test_x.py", "n", {"tmp_path", "capsys"}, {"parametrize"}) is None


def test_a_marker_of_another_tier_set_by_hand_is_refused():
    problem = tier_problem(TESTS / "unit" / "test_x.py", "n", set(), {"integration"})
    assert problem is not None and "integration" in problem
    assert "third_party" in tier_problem(TESTS / "fmu" / "test_x.py", "n", set(), {"third_party", "fmu_build"})
    assert tier_problem(TESTS / "third_party" / "test_x.py", "n", set(), {"third_party"}) is None


def test_a_test_outside_the_folders_is_refused():
    problem = tier_problem(TESTS / "test_x.py", "tests/test_x.py::test_y", set(), set())
    assert problem.startswith("tests/test_x.py: ") and "tier folders" in problem


def test_temporary_files_of_the_run_and_its_children_go_into_pytests_folder(tmp_path_factory):
    session = Path(tempfile.gettempdir())
    assert session.is_relative_to(tmp_path_factory.getbasetemp())
    assert os.environ["TMPDIR"] == str(session) and Path(tempfile.mkdtemp()).parent == session


def test_a_disk_without_room_for_the_run_is_refused_in_one_line(tmp_path):
    free = shutil.disk_usage(tmp_path).free
    problem = free_space_problem(tmp_path, needed=free + 2**40)
    assert problem is not None and "\n" not in problem and str(tmp_path) in problem and "GiB free" in problem
    assert free_space_problem(tmp_path, needed=1) is None
