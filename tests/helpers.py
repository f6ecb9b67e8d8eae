"""Building small third-party FMUs for tests with plain pythonfmu (not our build code)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"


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
    aborts about half of all processes at exit (see fmus/pythonfmu_compat.py)."""
    from fmus.pythonfmu_compat import disarm_exit_hook

    fmu = pythonfmu_build(script, out)
    patched = fmu.with_suffix(".patched")
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(patched, "w", zipfile.ZIP_DEFLATED) as sink:
        for item in source.infolist():
            data = source.read(item)
            sink.writestr(item, disarm_exit_hook(data) if item.filename.endswith(".so") else data)
    patched.replace(fmu)
    return fmu
