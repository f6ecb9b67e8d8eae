"""The tier markers as a user selects with them: pytest -m "not integration" collects
exactly tests/unit, -m third_party only tests/third_party (pytest's own collection, in
child processes: too slow for the unit tier; the rules themselves: tests/unit/test_tiers.py)."""

from __future__ import annotations

import subprocess
import sys

from tests.paths import ROOT


def test_the_fast_loop_is_the_unit_folder_and_the_other_folders_are_marked():
    """pytest -m "not integration" selects exactly tests/unit (collection only)."""
    def collected(*arguments: str) -> set[str]:
        completed = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:randomly",
                                    "-p", "no:cacheprovider", *arguments], cwd=ROOT, capture_output=True, text=True,
                                   timeout=300)
        assert completed.returncode == 0, completed.stdout[-2000:] + completed.stderr[-2000:]
        return {line.split("::")[0] for line in completed.stdout.splitlines() if "::" in line}

    fast = collected("-m", "not integration")
    assert fast and all(path.startswith("tests/unit/") for path in fast), sorted(fast)
    # every test file of the unit folder (the folder's own files: one collection fewer)
    assert fast == {path.relative_to(ROOT).as_posix() for path in (ROOT / "tests" / "unit").glob("test_*.py")}
    assert all(path.startswith("tests/third_party/") for path in collected("-m", "third_party"))
