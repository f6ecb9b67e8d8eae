"""The house rules that keep the code readable: a generic core that imports nothing
of the application, no import circles (lazy imports inside functions included),
modules small enough to read in one sitting.

Every list these checks walk is read from the tree, never kept here by hand: the
shipped packages from pyproject.toml, the core from the files in orchestrator/, the
application from everything else that ships, the files to measure from git."""

from __future__ import annotations

import ast
import re
import subprocess
import tomllib
from pathlib import Path

import pytest

from tests.paths import ROOT

#: The package whose own files are the generic core (docs/design.md, "Layers"); its
#: sub-packages (orchestrator/tora) and the other shipped packages are the application.
CORE_PACKAGE = "orchestrator"
MAX_LINES = 600
SOURCE_SUFFIXES = (".py", ".c", ".h")


def _shipped_packages() -> list[str]:
    """The top-level packages pyproject.toml ships (controller, fmus, orchestrator)."""
    with open(ROOT / "pyproject.toml", "rb") as handle:
        include = tomllib.load(handle)["tool"]["setuptools"]["packages"]["find"]["include"]
    return sorted({name.split(".")[0] for name in include})


PACKAGES = tuple(_shipped_packages())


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


def _is_facade(path: Path) -> bool:
    """A module that only re-exports another (docstring, relative imports, __all__):
    orchestrator/api.py, kept at its path for the users of the application's API."""
    body = ast.parse(path.read_text()).body
    return bool(body) and all(
        (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant))
        or (isinstance(node, ast.ImportFrom) and node.level > 0 and node.module)
        or (isinstance(node, ast.Assign) and [ast.unparse(t) for t in node.targets] == ["__all__"])
        for node in body
    ) and any(isinstance(node, ast.ImportFrom) for node in body)


def _core_paths() -> dict[str, Path]:
    """The core: the package's own files (orchestrator/*.py), less the facades."""
    return {name: path for name, path in _modules().items()
            if path.parent == ROOT / CORE_PACKAGE and not _is_facade(path)}


def _application(modules) -> set[str]:
    """Everything shipped that is not the core: the other packages, the core package's
    sub-packages (orchestrator/tora) and the facades over them."""
    core = set(_core_paths())
    return {m for m in modules if m not in core}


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


def test_the_core_and_the_application_are_read_from_the_tree(graph):
    core, application = set(_core_paths()), _application(graph)
    # every file of orchestrator/ but the facade is core (the modules issue 23 found
    # missing from a hand-kept list among them), and every sub-package is application
    expected = {f"{CORE_PACKAGE}.{p.stem}" for p in (ROOT / CORE_PACKAGE).glob("*.py") if p.stem != "__init__"}
    assert core | {CORE_PACKAGE} >= expected - {f"{CORE_PACKAGE}.api"}
    assert {"orchestrator.archives", "orchestrator.binaries", "orchestrator.csvfile", "orchestrator.startup_gc"} <= core
    assert "orchestrator.api" in application and "orchestrator.tora.cli" in application
    assert {"controller", "fmus"} <= {m.split(".")[0] for m in application}
    assert not core & application


def test_the_core_never_imports_the_application(graph):
    core, application = set(_core_paths()), _application(graph)
    offending = {module: sorted(graph[module] & application) for module in core}
    assert not any(offending.values()), offending


#: The build toolkit: generic, below every model folder (docs/development.md, "The layers").
TOOLKIT_PACKAGE = "fmus.toolkit"
#: What the toolkit must not import: the models' own code and everything above them.
NOT_BELOW_THE_TOOLKIT = ("controller", "fmus.build", "orchestrator.tora", "orchestrator.api")


def _model_folder_modules(modules) -> set[str]:
    """The modules of fmus/<Model>/ (recipes, slave scripts, models)."""
    return {m for m in modules if m.startswith("fmus.") and m.split(".")[1][:1].isupper()}


def _names_under(modules, prefixes) -> set[str]:
    return {m for m in modules if any(m == p or m.startswith(p + ".") for p in prefixes)}


def test_the_toolkit_imports_no_model_and_nothing_above_it(graph):
    toolkit = _names_under(graph, (TOOLKIT_PACKAGE,))
    assert {"fmus.toolkit.native_build", "fmus.toolkit.pythonfmu_build", "fmus.toolkit.system_fmu"} <= toolkit
    above = _model_folder_modules(graph) | _names_under(graph, NOT_BELOW_THE_TOOLKIT)
    offending = {module: sorted(graph[module] & above) for module in toolkit}
    assert not any(offending.values()), offending


def test_a_model_folder_never_imports_the_application(graph):
    models = _model_folder_modules(graph)
    assert {"fmus.ToraPlant.recipe", "fmus.ToraPlantNative.recipe", "fmus.ToraClosedLoop.recipe"} <= models
    application = _names_under(graph, ("fmus.build", "orchestrator.tora", "orchestrator.api"))
    offending = {module: sorted(graph[module] & application) for module in models}
    assert not any(offending.values()), offending


def test_the_toolkit_rule_finds_a_toolkit_module_that_imports_a_model(graph):
    planted = {**graph, "fmus.toolkit.planted": {"fmus.ToraPlant.recipe"}}
    toolkit = _names_under(planted, (TOOLKIT_PACKAGE,))
    above = _model_folder_modules(planted) | _names_under(planted, NOT_BELOW_THE_TOOLKIT)
    assert {m for m in toolkit if planted[m] & above} == {"fmus.toolkit.planted"}


def test_a_facade_is_told_from_a_module_that_does_work(tmp_path):
    facade, worker = tmp_path / "facade.py", tmp_path / "worker.py"
    facade.write_text('"""Doc."""\nfrom .tora.api import simulate\n__all__ = ["simulate"]\n')
    worker.write_text('"""Doc."""\nfrom .tora.api import simulate\n__all__ = ["simulate"]\nLIMIT = 3\n')
    assert _is_facade(facade) and not _is_facade(worker)
    assert _is_facade(ROOT / CORE_PACKAGE / "api.py")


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


def _source_files() -> list[Path]:
    """Every Python and C file of the project: the files git tracks or would (the checkout CI and
    developers run in), else every file below the project's top-level folders."""
    listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            capture_output=True)
    if listed.returncode == 0 and listed.stdout:
        files = [ROOT / name for name in listed.stdout.decode().split("\0") if name]
    else:
        files = [p for p in ROOT.rglob("*") if not any(part.startswith(".") or part in ("build", "results")
                                                       or part.endswith(".egg-info") for part in p.relative_to(ROOT).parts)]
    return sorted(p for p in files if p.suffix in SOURCE_SUFFIXES and p.is_file())


def _too_long(paths, base: Path = ROOT) -> dict[str, int]:
    return {str(p.relative_to(base)): n for p in paths if (n := len(p.read_text().splitlines())) > MAX_LINES}


def test_no_file_is_longer_than_one_sitting():
    """Python and C alike: the packages, the tests and their C hosts, tools, benchmarks."""
    files = _source_files()
    folders = {p.relative_to(ROOT).parts[0] for p in files}
    assert {*PACKAGES, "tests", "tools"} <= folders, folders
    assert any(p.suffix == ".c" and p.parts[-3:-1] == ("tests", "data") for p in files)
    assert not (long := _too_long(files)), long


def test_a_file_over_the_limit_is_found(tmp_path):
    long, short = tmp_path / "long.c", tmp_path / "short.py"
    long.write_text("int x;\n" * (MAX_LINES + 1))
    short.write_text("x = 1\n" * MAX_LINES)
    assert _too_long([long, short], tmp_path) == {"long.c": MAX_LINES + 1}


# -- C -------------------------------------------------------------------------------------
#: The layers of the native FMUs' C code, lowest first (fmus/toolkit/native/model.h): a file
#: includes only headers of layers below its own (and its own header); only the glue
#: of an FMI version includes that version's headers.
C_LAYER_OF_HEADER = {"python_parity.h": 0, "dp45.h": 1, "model_guid.h": 1, "model.h": 2}
#: The sources of fmus/toolkit/native/ below the glue, by the header they implement.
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


def test_the_native_c_includes_follow_the_layers():
    native = [p for p in _c_files() if p.parent.name == "native" or p.parent.name.endswith("Native")]
    unknown = [p.name for p in native if p.parent.name == "native" and not GLUE.search(p.name)
               and C_HEADER_OF_SOURCE.get(p.name, p.name) not in C_LAYER_OF_HEADER]
    assert not unknown, f"give these files a layer in tests/unit/test_layers.py (C_LAYER_OF_HEADER): {unknown}"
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
