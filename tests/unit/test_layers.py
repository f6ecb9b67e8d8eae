"""The house rules that keep the code readable: a generic core that imports nothing
of the application, no import circles (lazy imports inside functions included),
modules small enough to read in one sitting."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from tests.paths import ROOT

PACKAGES = ("controller", "fmus", "orchestrator")
#: The application: the controller, the FMUs, the TORA sub-package and the API facade
#: that re-exports it.  Everything else in orchestrator/ is the generic core.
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


def _core(modules) -> set[str]:
    """orchestrator and its modules, less the application's."""
    return {m for m in modules if (m == "orchestrator" or m.startswith("orchestrator."))
            and not any(m == a or m.startswith(a + ".") for a in APPLICATION)}


def test_the_core_never_imports_the_application(graph):
    core = _core(graph)
    assert {"orchestrator.master", "orchestrator.fmu_slave", "orchestrator.ssp"} <= core
    offending = {
        module: sorted(t for t in targets if t.startswith(APPLICATION))
        for module, targets in graph.items()
        if module in core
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


# -- C -------------------------------------------------------------------------------------
#: The layers of the native FMUs' C code, lowest first (fmus/native/model.h): a file
#: includes only headers of layers below its own (and its own header); only the glue
#: of an FMI version includes that version's headers.
C_LAYER_OF_HEADER = {"python_parity.h": 0, "dp45.h": 1, "model_guid.h": 1, "model.h": 2}
#: The sources of fmus/native/ below the glue, by the header they implement.
C_HEADER_OF_SOURCE = {"python_parity.c": "python_parity.h", "dp45.c": "dp45.h", "instance.c": "model.h"}
GLUE = re.compile(r"fmi\d_functions\.c$")


def _c_files() -> list[Path]:
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*") if p.suffix in (".c", ".h"))


def _c_layer(path: Path) -> int:
    """0 the Python-parity helpers, 1 the integrator, 2 the neutral model interface and
    its core, 3 a model (fmus/<Model>Native/) or the glue of an FMI version."""
    if path.parent.name == "native" and not GLUE.search(path.name):
        return C_LAYER_OF_HEADER[C_HEADER_OF_SOURCE.get(path.name, path.name)]
    return 3


def _includes(path: Path) -> list[str]:
    return re.findall(r'^\s*#\s*include\s+"([^"]+)"', path.read_text(), flags=re.MULTILINE)


def test_no_c_file_is_longer_than_one_sitting():
    assert _c_files(), "no C files found"
    long = {str(p.relative_to(ROOT)): n for p in _c_files() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long


def test_the_native_c_includes_follow_the_layers():
    native = [p for p in _c_files() if p.parent.name == "native" or p.parent.name.endswith("Native")]
    unknown = [p.name for p in native if p.parent.name == "native" and not GLUE.search(p.name)
               and C_HEADER_OF_SOURCE.get(p.name, p.name) not in C_LAYER_OF_HEADER]
    assert not unknown, f"give these files a layer in tests/test_layers.py: {unknown}"
    assert len(native) >= 10, native
    offending = []
    for path in native:
        layer = _c_layer(path)
        for header in _includes(path):
            if header.startswith("fmi"):
                if not GLUE.search(path.name):
                    offending.append(f"{path.name} includes {header}: only the FMI glue may")
            elif header not in C_LAYER_OF_HEADER:
                offending.append(f"{path.name} includes {header}, which is no layer's header")
            elif C_LAYER_OF_HEADER[header] >= layer and header not in (path.name, C_HEADER_OF_SOURCE.get(path.name)):
                offending.append(f"{path.name} (layer {layer}) includes {header} (layer {C_LAYER_OF_HEADER[header]})")
    assert not offending, offending
