"""One folder per FMU under fmus/, each listed in fmus/build.py with its recipe, readme
and reference sets; nothing else beside them but the toolkit (docs/development.md,
"Where a new piece goes")."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fmus import build
from fmus.toolkit.native_build import NativeFmu
from fmus.toolkit.pythonfmu_build import FmuRecipe
from fmus.toolkit.reference_sets import reference_files
from fmus.toolkit.system_fmu import SystemFmuRecipe
from tests.paths import ROOT

KIND = {**dict.fromkeys(build.PYTHONFMU_MODELS, FmuRecipe), **dict.fromkeys(build.NATIVE_MODELS, NativeFmu),
        **dict.fromkeys(build.SYSTEM_MODELS, SystemFmuRecipe)}


def test_every_fmu_folder_is_listed_and_every_listed_fmu_has_its_folder():
    folders = {p.name for p in build.FMU_FOLDER.iterdir() if p.is_dir() and p.name[:1].isupper()}
    assert folders == set(KIND)
    assert len(KIND) == len(build.PYTHONFMU_MODELS) + len(build.NATIVE_MODELS) + len(build.SYSTEM_MODELS)
    others = {p.name for p in build.FMU_FOLDER.iterdir() if p.is_dir() and not p.name[:1].isupper()}
    assert others <= {"toolkit", "__pycache__"}, others


@pytest.mark.parametrize("model", sorted(KIND))
def test_each_folder_has_its_recipe_readme_and_reference_sets(model):
    folder = build.FMU_FOLDER / model
    module = build.recipe_module(model)
    recipe = module.recipe()
    assert isinstance(recipe, KIND[model])
    assert (recipe.folder if hasattr(recipe, "folder") else recipe.source.parent) == folder
    assert getattr(recipe, "model_name", getattr(recipe, "model_identifier", None)) == model
    assert (folder / "README.md").read_text().startswith(f"# {model}\n")
    assert any(path.name == f"{model}_ref.csv" for path in reference_files(folder))


def test_an_unknown_model_is_refused_with_one_line():
    with pytest.raises(KeyError, match="NoSuchModel: not an FMU of this project"):
        build.recipe_module("NoSuchModel")


def test_the_old_hold_command_still_works_with_one_deprecation_line(tmp_path):
    source = tmp_path / "in.csv"
    source.write_text("time,Q1\n0.0,1.0\n0.001,2.0\n")
    runs = {}
    for module in ("fmus.native_variants", "fmus.toolkit.model_exchange"):
        target = tmp_path / f"{module}.csv"
        runs[module] = subprocess.run([sys.executable, "-m", module, "hold", str(source), str(target)], cwd=ROOT,
                                      capture_output=True, text=True, timeout=60)
        assert runs[module].returncode == 0, runs[module].stderr
        assert target.read_text().splitlines() == ["time,Q1", "0.0,1.0", "0.001,1.0", "0.001,2.0"]
    assert runs["fmus.toolkit.model_exchange"].stderr == ""
    old = runs["fmus.native_variants"].stderr.splitlines()
    assert len(old) == 1 and "fmus.toolkit.model_exchange" in old[0] and "0.3.0" in old[0]


def test_build_model_refuses_what_a_recipe_cannot_give_before_building(tmp_path):
    with pytest.raises(ValueError, match="ToraPlant: a pythonfmu FMU is FMI 2.0 only, not 3.0"):
        build.build_model("ToraPlant", tmp_path, version="3.0")
    with pytest.raises(ValueError, match="ToraClosedLoop: a system FMU is built from its system"):
        build.build_model("ToraClosedLoop", tmp_path)
    assert not any(tmp_path.iterdir())
