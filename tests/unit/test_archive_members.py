"""Archive member names that would leave the archive are refused, the ones inside pass; an FMU
is extracted without what no simulation reads; integers are parsed exactly at the limits."""

from __future__ import annotations

import zipfile

import pytest

from orchestrator.archives import check_member_name, extracted
from orchestrator.fmu_slave import parse_value
from orchestrator.protocol import MasterError


@pytest.mark.parametrize("name", ["", "/x", "..", "a/../../b", "a\\b", "C:x", "x\x00y"])
def test_member_names_that_leave_the_archive(name, tmp_path):
    with pytest.raises(MasterError, match="only paths inside the archive"):
        check_member_name(name, tmp_path / "a.zip")


def test_member_names_inside_the_archive_pass(tmp_path):
    for name in ("resources/ToraPlant.fmu", "a/b/c.txt", "x..y/z"):
        assert check_member_name(name, tmp_path / "a.zip") == name


def test_an_fmu_is_extracted_without_what_no_simulation_reads(tmp_path):
    fmu = tmp_path / "Model.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        for name in ("modelDescription.xml", "binaries/linux64/Model.so", "resources/data.txt",
                     "extra/org.fmi-standard.fmi-ls-ref/reference.csv", "documentation/index.html",
                     "sources/model.c", "extras.txt"):
            archive.writestr(name, "x")
    folder = extracted(fmu)
    found = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
    assert found == ["binaries/linux64/Model.so", "extras.txt", "modelDescription.xml", "resources/data.txt"]


def test_a_left_out_member_that_leaves_the_archive_is_still_refused(tmp_path):
    fmu = tmp_path / "Evil.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("modelDescription.xml", "x")
        archive.writestr("extra/../../escaped.txt", "x")
    with pytest.raises(MasterError, match="only paths inside the archive"):
        extracted(fmu)
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_integer_parsing_is_exact_at_the_limits():
    assert parse_value("Integer", "2147483647", "x") == 2**31 - 1
    assert parse_value("Integer", -(2**31), "x") == -(2**31)
    assert parse_value("Integer", " 7 ", "x") == 7 and parse_value("Integer", 3, "x") == 3
    with pytest.raises(MasterError, match="not an Integer"):  # an Integer is an integer literal (docs/usage.md)
        parse_value("Integer", 3.0, "x")
    with pytest.raises(MasterError, match="outside the 32-bit"):
        parse_value("Integer", 2**63, "x")
