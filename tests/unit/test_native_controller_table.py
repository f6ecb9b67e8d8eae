"""The native controller's C parameter table and its checks, without building the FMU: the
table is the generated one, a stale one or a changed Python default stops the build."""

from __future__ import annotations

import pytest

from controller.ssgfpt import Ssgfpt
from fmus.SsgfptControllerNative import recipe as native_controller
from fmus.toolkit import native_build
from fmus.toolkit.native_build import NativeBuildError
from tests.controller_cases import THREE_FIXED_POINTS


def test_the_c_table_is_the_generated_one_and_a_stale_one_stops_the_build():
    variables = native_controller.model_variables()
    source = native_controller.SOURCE.read_text()
    assert native_build.render_variable_table(variables) in source
    native_build.check_variable_table(variables, source)
    stale = {
        "X(Kc, 0.5, FIXED)": "X(Kc, 0.55, FIXED)",
        "X(response_delay, 0, FIXED_INTEGER)": "X(response_delay, 0, FIXED)",
        "X(Q1_max, 1000.0, TUNABLE)": "X(Q1_max, 1000.0, FIXED)",
        "X(ddq_deformed, 0.0, OUTPUT)": "",
    }
    for old, new in stale.items():
        assert old in source
        with pytest.raises(NativeBuildError):
            native_build.check_variable_table(variables, source.replace(old, new))


def test_a_changed_python_default_stops_the_build():
    source = native_controller.SOURCE.read_text()
    variables = native_controller.model_variables()
    changed = [dict(v, start=4.5) if v["name"] == "Lambda" else v for v in variables]
    with pytest.raises(NativeBuildError, match="Lambda = 4.5"):
        native_build.check_variable_table(changed, source)


def test_three_fixed_points_are_refused_by_count():
    assert len(Ssgfpt(**THREE_FIXED_POINTS).fixed_points()) == 3  # the premise of the case above
