"""The project's own system: the TORA plant and the SSGFPT controller in closed loop.

The default system (docs/design.md, "Coupling") and how to build it.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..protocol import Connection
from ..ssp import SystemSpec, write_ssp
from ..stopping import signals_deferred
from ..tempfolders import make_temp_folder, private_temp_root, remove_tree, sweep_up
from .application_system import application_system, jacobi_set
from .constants import (
    AXES,
    DEFAULT_BUILD_DIR,
    INSTANCE_OF_MODEL,
    JACOBI_PARAMETER_SET,
    NATIVE_INSTANCE_OF_MODEL,
    NATIVE_SYSTEM_FILE,
    SYSTEM_FILE,
)

__all__ = [
    "NATIVE_SHORTHAND",
    "build_default_system",
    "build_products",
    "platform_lines",
    "closed_loop_connections",
    "default_cache",
    "default_system",
    "resolve_system",
    "write_closed_loop",
]

#: What the plant sends to the controller.
SIGNALS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in AXES]


def closed_loop_connections(controller: str = "controller", plant: str = "plant") -> list[Connection]:
    """plant.{q,dq,ddq}{1,2,3} -> controller, controller.Q1 -> plant.Q1."""
    connections = [Connection(plant, name, controller, name) for name in SIGNALS]
    connections.append(Connection(controller, "Q1", plant, "Q1"))
    return connections


def build_default_system(out_dir: Path = DEFAULT_BUILD_DIR, native: bool = True, platforms=None) -> Path:
    """Build the FMUs, ToraClosedLoop.ssp and ToraClosedLoop.fmu into out_dir; returns the .ssp path.

    With ``native`` also the native FMUs and, where both were built (a C compiler is
    present), ToraClosedLoopNative.ssp: the same system of the native FMUs, and their
    FMI 3.0 variants in ``fmi3/`` (fmus/build.py).  The native FMUs get a
    binary for each of ``platforms`` (default: every platform of
    orchestrator/compilers.py whose compiler is on the machine).

    Everything is built in a staging folder inside out_dir and renamed into place
    only when all is complete, so an interrupted build leaves no FMU that looks
    complete and is not; its temporary files (pythonfmu's, the compilers') go to a
    folder of the build, removed however it ends.  One build at a time writes an
    out_dir: a second one waits for the first (``flock`` on :data:`BUILD_LOCK`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with _build_lock(out_dir), private_temp_root("tora-build-"):
        sweep_up(out_dir)  # the staging folders of killed builds
        stage = make_temp_folder(STAGE_PREFIX, dir=out_dir)
        try:
            _build_into(stage, native, platforms)
            _move_into_place(stage, out_dir, native)
        finally:
            with signals_deferred():
                remove_tree(stage)
    return out_dir / SYSTEM_FILE


#: In an out_dir: held while a build writes it.
BUILD_LOCK = ".build.lock"
#: The staging folder of a build in its out_dir (stamped: a later build removes a killed one's).
STAGE_PREFIX = ".tora-build-"


@contextmanager
def _build_lock(out_dir: Path) -> Iterator[None]:
    import fcntl
    import logging
    import os

    descriptor = os.open(out_dir / BUILD_LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            logging.getLogger("tora_cosim.build").warning("another build is writing %s: waiting for it", out_dir)
            fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)  # releases the lock


def _build_into(stage: Path, native: bool, platforms) -> None:
    from fmus.build import FMI3_FOLDER, build_all, build_native_fmi3, build_system

    from ..compilers import select_platforms

    if platforms is None:
        platforms = select_platforms().targets
    fmus = build_all(stage, native=native, platforms=platforms)
    if all(model in fmus for model in NATIVE_INSTANCE_OF_MODEL):
        write_closed_loop(stage / NATIVE_SYSTEM_FILE, "ToraClosedLoopNative", fmus, NATIVE_INSTANCE_OF_MODEL)
        fmi3 = build_native_fmi3(stage / FMI3_FOLDER, platforms=platforms)
        system = closed_loop_system("ToraClosedLoopNative", fmi3, NATIVE_INSTANCE_OF_MODEL)
        write_ssp(stage / FMI3_FOLDER / NATIVE_SYSTEM_FILE, system)
        build_system(system, stage / FMI3_FOLDER, JACOBI_PARAMETER_SET, fmi_version="3.0")
    write_closed_loop(stage / SYSTEM_FILE, "ToraClosedLoop", fmus, INSTANCE_OF_MODEL)
    from .sensed import write_sensed_systems

    write_sensed_systems(stage, fmus)  # plant -> sensor -> controller, where the sensor FMUs were built


def _move_into_place(stage: Path, out_dir: Path, native: bool) -> None:
    """Rename every product of the stage into out_dir (a stop signal waits for the
    last rename; a folder such as fmi3/ replaces the earlier one whole); native
    products not built this time are removed, since they would name FMUs of an
    earlier build."""
    import os

    from fmus.build import FMI3_FOLDER

    with signals_deferred():
        products = sorted(stage.iterdir())
        for path in products:
            if path.is_dir():
                remove_tree(out_dir / path.name)
            os.replace(path, out_dir / path.name)
        from .sensed import NATIVE_SENSED_SYSTEM_FILE

        if native and NATIVE_SENSED_SYSTEM_FILE not in {path.name for path in products}:
            (out_dir / NATIVE_SENSED_SYSTEM_FILE).unlink(missing_ok=True)
        if native and NATIVE_SYSTEM_FILE not in {path.name for path in products}:
            (out_dir / NATIVE_SYSTEM_FILE).unlink(missing_ok=True)
            (out_dir / NATIVE_SYSTEM_FILE).with_suffix(".fmu").unlink(missing_ok=True)
            remove_tree(out_dir / FMI3_FOLDER)


def write_closed_loop(path: Path, name: str, fmus: dict[str, Path], instance_of_model: dict[str, str]) -> Path:
    """Write the closed loop of these FMUs (model name -> file; model -> instance, in
    stepping order) with the default experiment and the Jacobi parameter set, and
    the same system as one FMU beside it (``fmus/toolkit/system_fmu.py``)."""
    from fmus.build import build_system

    system = closed_loop_system(name, fmus, instance_of_model)
    ssp = write_ssp(path, system)
    # The same system as one FMU (<name>.fmu); the container steps Jacobi-like.
    build_system(system, path.parent, JACOBI_PARAMETER_SET)
    return ssp


def closed_loop_system(name: str, fmus: dict[str, Path], instance_of_model: dict[str, str]) -> SystemSpec:
    """The closed loop of these FMUs with the default experiment and the Jacobi parameter set."""
    return application_system(name, fmus, instance_of_model, closed_loop_connections(),
                              {JACOBI_PARAMETER_SET: jacobi_set()})


#: ``--system native``: the all-native system (both FMUs in C) of the user cache.
NATIVE_SHORTHAND = "native"
#: ``--system sensed`` / ``sensed-native``: the sensed loops (orchestrator/tora/sensed.py) of the user cache.
SENSED_SHORTHANDS = {"sensed": False, "sensed-native": True}


def resolve_system(system: str | Path | None) -> Path:
    """The system file a user named: a path as given, None for the default system, or
    the shorthand ``native`` (when no file of that name exists) for the all-native one,
    ``sensed`` / ``sensed-native`` for the sensed loops."""
    if system is None:
        return default_system()
    if str(system) == NATIVE_SHORTHAND and not Path(system).exists():
        return default_system(native=True)
    if str(system) in SENSED_SHORTHANDS and not Path(system).exists():
        return default_system(native=SENSED_SHORTHANDS[str(system)], sensed=True)
    return Path(system)


def default_system(build_dir: Path | None = None, native: bool = False, sensed: bool = False) -> Path:
    """The default system file (with ``native``: ToraClosedLoopNative.ssp; with
    ``sensed``: ToraClosedLoopSensed[Native].ssp), built first if it is missing or stale.

    Without ``build_dir`` it lives in the per-user cache, never in the caller's
    working folder: ``$XDG_CACHE_HOME/tora-cosim/<version>/build/`` (default
    ``~/.cache/tora-cosim/<version>/build/``), rebuilt when the FMU sources change.
    ``tora-cosim build --out DIR`` puts the FMUs where a user wants them."""
    name = NATIVE_SYSTEM_FILE if native else SYSTEM_FILE
    if sensed:
        from .sensed import NATIVE_SENSED_SYSTEM_FILE, SENSED_SYSTEM_FILE

        name = NATIVE_SENSED_SYSTEM_FILE if native else SENSED_SYSTEM_FILE
    if build_dir is not None:
        path = Path(build_dir) / name
        if not path.exists():
            build_default_system(Path(build_dir), native=native)
        return path
    return _cached_system().with_name(name)


def default_cache() -> Path:
    """Where :func:`default_system` builds: the user cache, one folder per version."""
    from .. import __version__
    from ..environment import user_cache_root

    return user_cache_root() / "tora-cosim" / __version__ / "build"


def _sources_digest() -> str:
    """A digest of the files the default system is built from (the fmus and controller
    packages), so that a source checkout never runs FMUs of older sources."""
    import hashlib

    import controller
    import fmus

    digest = hashlib.sha256()
    for package in (fmus, controller):
        root = Path(package.__file__).resolve().parent
        for path in sorted(root.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _cached_system() -> Path:
    """The system in the user cache: built into a fresh folder beside it and renamed
    into place, so that concurrent first uses never see half a build."""
    import shutil

    folder = default_cache()
    path, stamp = folder / SYSTEM_FILE, folder / "sources.sha256"
    digest = _sources_digest()
    if path.exists() and stamp.exists() and stamp.read_text().strip() == digest:
        return path
    folder.parent.mkdir(parents=True, exist_ok=True)
    sweep_up(folder.parent)  # what killed first uses left
    fresh = make_temp_folder(STAGE_PREFIX, dir=folder.parent)
    try:
        from ..compilers import HOST_PLATFORM

        build_default_system(fresh, platforms=(HOST_PLATFORM,))  # it runs here: no cross binaries needed
        (fresh / "sources.sha256").write_text(digest + "\n")
        stale = make_temp_folder(".tora-stale-", dir=folder.parent)
        if folder.exists():
            folder.rename(stale / "build")  # a reader that has it open keeps its files
        try:
            fresh.rename(folder)
        except OSError:  # another process put its build there first: use that one
            pass
        shutil.rmtree(stale, ignore_errors=True)
    finally:
        shutil.rmtree(fresh, ignore_errors=True)
    return path


def build_products(out_dir: Path = DEFAULT_BUILD_DIR, platforms=None) -> list[Path]:
    """``tora-cosim build``: every FMU and system file, built into out_dir (the native
    FMUs for ``platforms``, default every platform whose compiler is here)."""
    ssp = build_default_system(Path(out_dir), platforms=platforms)
    native = Path(out_dir) / NATIVE_SYSTEM_FILE
    from fmus.build import FMI3_FOLDER

    fmi3 = sorted((Path(out_dir) / FMI3_FOLDER).glob("*.fmu")) + sorted((Path(out_dir) / FMI3_FOLDER).glob("*.ssp"))
    from .sensed import NATIVE_SENSED_SYSTEM_FILE, SENSED_SYSTEM_FILE

    sensed = [Path(out_dir) / name for name in (SENSED_SYSTEM_FILE, NATIVE_SENSED_SYSTEM_FILE)]
    return (sorted(Path(out_dir).glob("*.fmu")) + fmi3 + [ssp] + ([native] if native.exists() else [])
            + [path for path in sensed if path.exists()])


#: Why an FMU of the project has no binary for a platform, by its kind.
PYTHONFMU_PLATFORMS = ("pythonfmu FMU: it needs a CPython on the host, and pythonfmu's library and "
                       "the project's loader shim are Linux x86-64 libraries")
CONTAINER_PLATFORMS = "fmpy's container: its library where fmpy ships one and every nested FMU has a binary"


def platform_lines(products: list[Path], skipped: dict[str, str]) -> list[str]:
    """``tora-cosim build``'s one line per FMU: the platforms it got, and for the native
    FMUs the platforms skipped and why (``skipped``: platform tuple -> reason)."""
    import zipfile

    from fmpy import read_model_description

    lines = []
    for path in products:
        if path.suffix != ".fmu":
            continue
        with zipfile.ZipFile(path) as archive:
            folders = sorted({name.split("/")[1] for name in archive.namelist()
                              if name.startswith("binaries/") and name.count("/") >= 2 and not name.endswith("/")})
        description = read_model_description(path, validate=False)
        tool = description.generationTool or ""
        got = ", ".join(folders) or "none"
        name = path
        if "pythonfmu" in tool.lower():
            lines.append(f"{name}: platforms {got} ({PYTHONFMU_PLATFORMS})")
        elif "container" in tool:
            lines.append(f"{name}: platforms {got} ({CONTAINER_PLATFORMS})")
        else:
            left_out = "; ".join(f"{platform}: {reason}" for platform, reason in skipped.items())
            lines.append(f"{name}: platforms {got}; skipped {left_out or 'none'}")
    return lines
