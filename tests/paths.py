"""Where the tests find the project: one definition for every tier's folder."""

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

#: The checkout (or source tree) the tests run from.
ROOT = Path(__file__).resolve().parents[1]
#: The suite's own FMU sources, C hosts and fixtures (tests/data).
DATA = ROOT / "tests" / "data"


def load_module_by_path(path: Path, name: str) -> ModuleType:
    """A module that ships inside an FMU (not part of a package), loaded once under a
    name of the tests' own."""
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses looks the module up while it builds the classes
        spec.loader.exec_module(module)
    return sys.modules[name]
