"""Truncated FMU and SSP archives, at every length: one-line errors, never a traceback."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.fmu_slave import FmuError, read_fmu_description
from orchestrator.ssp import SspError, load_ssp


@pytest.fixture(scope="module")
def archives(built):
    return (built / "ToraPlant.fmu").read_bytes(), (built / "ToraClosedLoop.ssp").read_bytes()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 0.999))
def test_truncated_zips_give_one_line_errors(tmp_path, archives, fraction):
    fmu, ssp = archives
    for content, reader, error in ((fmu, read_fmu_description, FmuError), (ssp, load_ssp, SspError)):
        path = tmp_path / "cut.zip"
        path.write_bytes(content[: int(len(content) * fraction)])
        with pytest.raises(error) as raised:
            result = reader(path)
            if hasattr(result, "close"):
                result.close()
        assert len(str(raised.value).splitlines()) == 1
