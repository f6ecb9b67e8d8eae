"""Test helpers: building small third-party FMUs with plain pythonfmu (not our build
code), finding the C compiler, telling which stepping loop ran, the closed forms of
the tracking law."""

from __future__ import annotations

import math
import os
import shlex
import shutil
import subprocess
import sys
import zipfile
from contextlib import contextmanager
from pathlib import Path


def pythonfmu_build(
    script: Path, out: Path, project_files=(), replacements: dict[str, str] | None = None, module: str | None = None
) -> Path:
    """`python -m pythonfmu build` of a staged copy of ``script`` (renamed to ``module``.py
    if given: variants of one script loaded in one process need module names of
    their own); returns the .fmu path."""
    stage = out / "stage"
    stage.mkdir(parents=True, exist_ok=True)
    text = Path(script).read_text()
    for old, new in (replacements or {}).items():
        text = text.replace(old, new)
    staged = stage / (f"{module}.py" if module else Path(script).name)
    staged.write_text(text)
    extra = []
    for source, name in project_files:
        shutil.copy(source, stage / name)
        extra.append(str(stage / name))
    completed = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", str(staged), "-d", str(out), *extra],
        capture_output=True, text=True, timeout=120,
    )
    if completed.returncode != 0:
        raise RuntimeError(completed.stderr)
    fmus = [p for p in out.glob("*.fmu")]
    assert len(fmus) == 1, fmus
    return fmus[0]


def plain_pythonfmu(script: Path, out: Path) -> Path:
    """A plain pythonfmu build, its exit hook disarmed: loaded in a process, the hook
    aborts about half of all processes at exit (see fmus/toolkit/pythonfmu_compat.py)."""
    from fmus.toolkit.pythonfmu_compat import disarm_exit_hook

    fmu = pythonfmu_build(script, out)
    patched = fmu.with_suffix(".patched")
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(patched, "w", zipfile.ZIP_DEFLATED) as sink:
        for item in source.infolist():
            data = source.read(item)
            sink.writestr(item, disarm_exit_hook(data) if item.filename.endswith(".so") else data)
    patched.replace(fmu)
    return fmu


def c_compiler() -> str | None:
    """The C compiler the project would use ($CC, else cc), if it is on PATH.  Only
    without one may a test of the project's C code skip; with one, a failing
    compile must fail the test."""
    command = shlex.split(os.environ.get("CC") or "cc")
    return shutil.which(command[0]) if command else None


def require_c_kernel() -> None:
    """Skip (visibly) only on a machine without a C compiler; with one, the C stepping
    kernel must build and load, else the test fails with the compiler's error."""
    import pytest

    from orchestrator import stepper

    if c_compiler() is None:
        pytest.skip("no C compiler ($CC or cc on PATH): the C stepping kernel cannot be built here")
    if stepper.library() is None:
        pytest.fail(f"a C compiler is present, but the C stepping kernel does not build: {stepper.kernel_problem()}")


def spy_on_loops(monkeypatch) -> list[str]:
    """A list that receives "kernel" or "python" each time an Execution runs its C
    kernel or its Python loop (so a test can assert which one actually ran)."""
    from orchestrator.master import Execution

    seen: list[str] = []
    for name, label in (("_run_kernel", "kernel"), ("_run_python", "python")):
        original = getattr(Execution, name)

        def wrapper(self, *args, _original=original, _label=label):
            seen.append(_label)
            return _original(self, *args)

        monkeypatch.setattr(Execution, name, wrapper)
    return seen


def default_nominal(axis: int, t: float) -> tuple[float, float]:
    """qN_i(t), qN_i'(t) of docs/design.md section 2, step 2, with the FMU defaults (the
    oracle's table, written from docs/design.md)."""
    from tests import oracle

    p = oracle.CONTROLLER_DEFAULTS
    amp, omega, phase = p[f"qN{axis}_amp"], p[f"qN{axis}_omega"], p[f"qN{axis}_phase"]
    return p[f"qN{axis}_offset"] + amp * math.sin(omega * t + phase), amp * omega * math.cos(omega * t + phase)


def kinematic_law(e0: float, de0: float, duration: float, lam: float) -> float:
    """The tracking error ``duration`` after (e0, e0') under (Λ + d/dt)² e = 0,
    eq. (8b): what the adaptive law realizes once the response equals the desired."""
    return (e0 + (de0 + lam * e0) * duration) * math.exp(-lam * duration)


@contextmanager
def loopback_dask_client(workers: int = 2):
    """A Dask scheduler and ``workers`` single-threaded worker processes on loopback, and a
    client of theirs; all stopped when the block ends."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    dask_client = Client(cluster, timeout="30s")
    try:
        yield dask_client
    finally:
        dask_client.close(timeout=30)
        cluster.close(timeout=30)


def serialized_states(execution) -> tuple[list[bytes], object]:
    """Every slave's FMU state serialized, and the master's values: a point to come back to."""
    blobs = []
    for slave in execution.slaves:
        handle = slave.get_state()
        blobs.append(slave.serialize_state(handle))
        slave.free_state(handle)
    return blobs, execution.values.copy()


def restore_serialized(execution, blobs: list[bytes], values, step_index: int) -> None:
    """Go back to what :func:`serialized_states` saved at ``step_index``."""
    for slave, blob in zip(execution.slaves, blobs):
        handle = slave.deserialize_state(blob)
        slave.set_state(handle)
        slave.free_state(handle)
    execution.step_index = step_index
    execution.values[:] = values
