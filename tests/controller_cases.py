"""Controller parameters that the native and the Python controller must both refuse
(tests/fmu/test_native_controller.py, tests/unit/test_native_controller_table.py)."""

from __future__ import annotations

#: Kc, Dc, Jc for which the SSGFPT map has three fixed points (found by a random
#: search over (0, 1)^3; tests/reliability/test_robustness.py refuses them in the Python FMU).
THREE_FIXED_POINTS = {"Kc": 0.3639211765245108, "Dc": 0.19440193583908325, "Jc": 0.025206178329937177}
