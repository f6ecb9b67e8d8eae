"""The sweep's grid syntax, read without running anything."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.tora.sweep import (
    SweepError,
    parse_values,
)


# -- planning, without a cluster ---------------------------------------------------------------------
def test_grid_syntax():
    assert parse_values("-2:-0.25:8") == [float(v) for v in np.linspace(-2, -0.25, 8)]
    assert parse_values("-2:-0.25:8")[0] == -2.0 and parse_values("-2:-0.25:8")[-1] == -0.25
    assert parse_values("true,false") == ["true", "false"]
    assert parse_values("3") == ["3"]
    for bad in ("1:2", "1:2:0", "a:2:3", "1:2:x", "1,,2"):
        with pytest.raises(SweepError):
            parse_values(bad)
