"""The closed-loop FMU's workaround for fmpy's container writer (unit tier: no FMU is built)."""

from __future__ import annotations

import json

import pytest


def test_the_workaround_fails_loudly_when_the_writer_is_fixed(tmp_path):
    from fmus.toolkit.system_fmu import ContainerDefectChanged, _container_library, map_fmi2_type_names

    config = tmp_path / "container.json"
    config.write_text(json.dumps({"variables": [{"variableType": "Float64"}],
                                  "connections": [{"variableType": "Float64"}]}))
    with pytest.raises(ContainerDefectChanged, match="fixed upstream"):
        map_fmi2_type_names(config, _container_library())
    config.write_text(json.dumps({"variables": [], "connections": [{"variableType": "Real"}]}))
    fake_library = tmp_path / "container_fmu.so"
    fake_library.write_bytes(b"\x7fELF RealIntegerBoolean")
    with pytest.raises(ContainerDefectChanged, match="no longer lists"):
        map_fmi2_type_names(config, fake_library)
    map_fmi2_type_names(config, _container_library())
    assert json.loads(config.read_text())["connections"][0]["variableType"] == "Float64"
