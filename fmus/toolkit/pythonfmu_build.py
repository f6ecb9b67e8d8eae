"""Build one FMU with pythonfmu from its recipe, then add what pythonfmu leaves out.

The FMU is staged in a temporary folder with module names of its own
(``<prefix>_...``), built by pythonfmu's ``FmuBuilder``, and post-processed with the
workarounds of ``pythonfmu_compat.py`` (checked first: pythonfmu 0.7.0 exactly):
pythonfmu's package under a private name, ``InitialUnknowns`` filled in, the loader
shim as ``binaries/linux64/<id>.so`` in front of pythonfmu's library (exit hook
disarmed), no Windows binary.  Units go into ``UnitDefinitions`` and each Real's
``unit`` attribute (``units.py``).  The FMU's readme goes to ``documentation/``.
Which FMUs there are, and their reference sets, is the project's (``fmus/build.py``).
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.stopping import signals_deferred

from . import pythonfmu_compat as compat
from .units import add_units, units_of_slave_module

__all__ = ["FmuRecipe", "RUNTIME_MODULE", "build_fmu"]

#: Staged into every pythonfmu FMU as ``<prefix>_runtime.py``.
RUNTIME_MODULE = Path(__file__).resolve().parent / "pythonfmu_runtime.py"


@dataclass(frozen=True)
class FmuRecipe:
    """What goes into one pythonfmu FMU: its model folder (``<prefix>_slave.py``, the
    modules it lists, README.md), the packages copied in under private names."""

    model_name: str
    prefix: str
    folder: Path
    modules: tuple[str, ...] = ()
    #: private package name -> the folder of a package copied in under that name.
    packages: dict[str, Path] = field(default_factory=dict)
    #: pythonfmu model options; the slaves save and restore their full state.
    options: dict[str, bool] = field(
        default_factory=lambda: {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
    )

    @property
    def slave_module(self) -> Path:
        """The module with the slave class (imported once per process)."""
        return self.folder / f"{self.prefix}_slave.py"

    @property
    def entry_name(self) -> str:
        """The script pythonfmu executes for every instance: one import line."""
        return f"{self.prefix}_fmu"


def build_fmu(recipe: FmuRecipe, out_dir: Path) -> Path:
    """Stage, build and post-process one FMU; returns the path of the .fmu."""
    compat.check_installed()
    from pythonfmu import FmuBuilder  # build-time dependency only

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    modules_before = set(sys.modules)
    path_before = list(sys.path)
    # An FMU of ours loaded earlier in this process left its modules (same names)
    # in sys.modules; the build must import the staged ones, and the loaded FMU keep its.
    loaded = {name: sys.modules.pop(name) for name in list(sys.modules) if name.startswith(f"{recipe.prefix}_")}
    try:
        with tempfile.TemporaryDirectory(prefix=f"tora-{recipe.prefix}-") as tmp:
            staging = Path(tmp) / "stage"
            staging.mkdir()
            script = staging / f"{recipe.entry_name}.py"
            script.write_text(compat.ENTRY_SCRIPT.format(model=recipe.model_name, module=recipe.slave_module.stem))
            shutil.copy2(recipe.slave_module, staging / recipe.slave_module.name)
            project_files = [staging / recipe.slave_module.name]
            for module in recipe.modules:
                shutil.copy2(recipe.folder / module, staging / module)
                project_files.append(staging / module)
            runtime = staging / f"{recipe.prefix}_runtime.py"
            shutil.copy2(RUNTIME_MODULE, runtime)
            project_files.append(runtime)
            for name, source in recipe.packages.items():
                shutil.copytree(source, staging / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
                project_files.append(staging / name)
            raw = Path(tmp) / f"{recipe.model_name}.fmu"
            # pythonfmu imports the staged modules here (0.1-0.4 s): a stop signal waits for
            # it, since one that lands inside that import (in the code dataclasses exec)
            # was seen to end the process with SIGINT after its clean exit.
            with signals_deferred():
                FmuBuilder.build_FMU(script, dest=raw, project_files=project_files, **recipe.options)
            # The builder imported the staged slave module: its tables give the units
            # (and, for a feedthrough FMU, its outputs' dependencies).
            slave_module = sys.modules[recipe.slave_module.stem]
            units = units_of_slave_module(slave_module)
            dependencies = getattr(slave_module, "OUTPUT_DEPENDENCIES", None)
            target = out_dir / f"{recipe.model_name}.fmu"
            _post_process(raw, target, recipe, units, dependencies)
    finally:
        # pythonfmu imports the slave script into this process and leaves its folder
        # on sys.path; a stale module would shadow the FMU's own copy later on.
        for name in set(sys.modules) - modules_before:
            del sys.modules[name]
        sys.modules.update(loaded)
        sys.path[:] = path_before
    return target


def _post_process(raw: Path, target: Path, recipe: FmuRecipe, units: dict[str, str],
                  dependencies: dict[str, tuple[str, ...]] | None = None) -> None:
    partial = target.with_suffix(".fmu.part")
    try:
        _write_archive(raw, partial, recipe, units, dependencies)
        partial.replace(target)
    except BaseException:  # an interrupted build leaves no part file
        partial.unlink(missing_ok=True)
        raise


def _write_archive(raw: Path, partial: Path, recipe: FmuRecipe, units: dict[str, str],
                   dependencies: dict[str, tuple[str, ...]] | None = None) -> None:
    # Level 1: nearly the size of the default level at a fifth of the time (the
    # reference CSVs are most of the bytes).
    with zipfile.ZipFile(raw) as source, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as sink:
        for item in source.infolist():
            data = source.read(item)
            name = compat.private_resource_name(item.filename, recipe.prefix)
            if name == "modelDescription.xml":
                sink.writestr(name, add_units(compat.complete_model_structure(data, dependencies), units))
            elif name.startswith("binaries/"):
                guid = compat.model_guid(source.read("modelDescription.xml"))
                entries = compat.platform_binaries(name, data, recipe.model_name, guid) if name.endswith(".so") else {}
                for entry, binary in entries.items():
                    _write_executable(sink, entry, binary)
            else:
                sink.writestr(name, data)
        readme = recipe.folder / "README.md"
        if readme.exists():
            sink.write(readme, "documentation/README.md")


def _write_executable(sink: zipfile.ZipFile, name: str, data: bytes) -> None:
    """A shared library entry with rwxr-xr-x permissions (as a compiler leaves it)."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o100755 << 16
    sink.writestr(info, data)
