"""The house rules that keep the code readable: a generic core that imports nothing
of the application, no import circles (lazy imports inside functions included),
modules small enough to read in one sitting."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("controller", "fmus", "orchestrator")
#: The generic co-simulation core: everything in orchestrator/ but the application
#: sub-package and the API facade that re-exports it.
CORE = {"orchestrator", "orchestrator.check", "orchestrator.fmu_slave", "orchestrator.master",
        "orchestrator.observers", "orchestrator.protocol", "orchestrator.session", "orchestrator.ssp",
        "orchestrator.tempfolders",
        "orchestrator.stepper"}
APPLICATION = ("controller", "fmus", "orchestrator.tora", "orchestrator.api")
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            if all(part.isidentifier() for part in parts):  # FMU folders are not packages
                found[".".join(parts)] = path
    return found


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Every project module this one imports, at any depth of the code."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            candidates = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            candidates = [f"{base}.{alias.name}" for alias in node.names] + [base]
        else:
            continue
        for candidate in candidates:
            while candidate and candidate not in known:
                candidate = candidate.rpartition(".")[0]
            if candidate and candidate != name:
                targets.add(candidate)
    return targets


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, set(modules)) for name, path in modules.items()}


def test_the_core_never_imports_the_application(graph):
    assert CORE <= set(graph), "a core module was renamed: update CORE"
    offending = {
        module: sorted(t for t in targets if t.startswith(APPLICATION))
        for module, targets in graph.items()
        if module in CORE
    }
    assert not any(offending.values()), offending


def test_there_are_no_import_circles(graph):
    """Package __init__ modules that only re-export their own submodules are not
    edges back from those submodules (a submodule never imports its package)."""
    state: dict[str, int] = {}
    circles = []

    def visit(module: str, trail: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph[module]):
            if module.startswith(target + "."):
                continue  # a submodule naming its own package is a relative import of a sibling
            if state.get(target) == 1:
                circles.append(trail[trail.index(target):] + [target] if target in trail else [module, target])
            elif target not in state:
                visit(target, trail + [target])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert not circles, circles


def test_no_module_is_longer_than_one_sitting():
    long = {str(p.relative_to(ROOT)): n for p in _modules().values() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long
