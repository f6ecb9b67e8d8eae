"""Where the tests find the project: one definition for every tier's folder."""

from pathlib import Path

#: The checkout (or source tree) the tests run from.
ROOT = Path(__file__).resolve().parents[1]
#: The suite's own FMU sources, C hosts and fixtures (tests/data).
DATA = ROOT / "tests" / "data"
