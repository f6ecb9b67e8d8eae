"""Running the native FMUs' binaries of each platform as a user of that platform would:
tests/data/platform_host.c, compiled by orchestrator/compilers.py for the platform, run
natively (Linux x86-64), under Wine (Windows x86-64) or under ``qemu-aarch64 -L
SYSROOT`` (Linux aarch64), on a job file (many jobs per process: Wine starts slowly).

When a platform's tools are missing its tests skip with the reason, except under
``CI=true``, where they fail: CI installs the tools (.ci/run).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from orchestrator import compilers
from tests.paths import DATA

HOST_SOURCE = DATA / "platform_host.c"
#: Wine 8.0 lacks bcryptprimitives.dll, which fmpy's (Rust) container DLL imports.
WINE_BCRYPTPRIMITIVES = DATA / "bcryptprimitives_for_wine.c"
#: FMI 3.0 tuples of the platforms the native FMUs ship binaries for.
TUPLES = tuple(compilers.PLATFORMS)
#: The Debian package of each platform's runner.
RUNNER_PACKAGES = {"x86_64-windows": "wine64", "aarch64-linux": "qemu-user"}


def wine_loader() -> str | None:
    """The Wine program: ``wine`` on PATH, else Debian's loader outside PATH."""
    found = shutil.which("wine") or shutil.which("wine64")
    if found:
        return found
    for candidate in ("/usr/lib/wine/wine64", "/usr/lib/wine/wine"):
        if os.access(candidate, os.X_OK):
            return candidate
    return None


def aarch64_sysroot() -> Path | None:
    """The cross libc's root (the folder whose lib/ has libc.so.6), for qemu's -L."""
    compiler = shutil.which(compilers.PLATFORMS["aarch64-linux"].compiler)
    if compiler is None:
        return None
    found = subprocess.run([compiler, "-print-file-name=libc.so.6"], capture_output=True, text=True).stdout.strip()
    path = Path(found)
    return path.resolve().parent.parent if path.is_absolute() and path.exists() else None


def missing_tools(platform: str) -> str | None:
    """Why the platform's binaries cannot be run here, or None."""
    if platform == "x86_64-linux":
        return None
    target = compilers.PLATFORMS[platform]
    if shutil.which(target.compiler) is None:
        return f"no {target.compiler} (Debian {target.package})"
    if platform == "x86_64-windows" and wine_loader() is None:
        return "no wine (Debian wine64)"
    if platform == "aarch64-linux":
        if shutil.which("qemu-aarch64") is None:
            return "no qemu-aarch64 (Debian qemu-user)"
        if aarch64_sysroot() is None:
            return "the aarch64 cross compiler names no libc.so.6 (Debian libc6-dev-arm64-cross)"
    return None


def require(platform: str) -> None:
    """Skip (fail under CI=true) when the platform's tools are missing."""
    why = missing_tools(platform)
    if why is None:
        return
    message = f"{platform} tests need {why}; .ci/run installs it"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true: {message}")
    pytest.skip(message)


@dataclass
class Runner:
    """The host program of one platform and how to start it."""

    platform: str
    program: Path
    folder: Path

    def path(self, path: Path) -> str:
        """A path as the host program sees it (Wine maps the Linux root to Z:)."""
        path = Path(path).resolve()
        return "Z:" + str(path).replace("/", "\\") if self.platform == "x86_64-windows" else str(path)

    def command(self, job_file: Path) -> tuple[list[str], dict[str, str]]:
        env = dict(os.environ)
        if self.platform == "x86_64-windows":
            prefix = self.folder / "wineprefix"
            prefix.mkdir(exist_ok=True)
            env.update(WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
            return [wine_loader(), str(self.program), self.path(job_file)], env
        if self.platform == "aarch64-linux":
            return ["qemu-aarch64", "-L", str(aarch64_sysroot()), str(self.program), str(job_file)], env
        return [str(self.program), str(job_file)], env

    def run(self, jobs: list[str], name: str = "jobs", timeout: float = 600) -> list[str]:
        """Run the jobs in one process; its stdout lines (a failure fails the test)."""
        job_file = self.folder / f"{name}.txt"
        job_file.write_text("\n".join(jobs) + "\n")
        command, env = self.command(job_file)
        completed = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
        assert completed.returncode == 0, (self.platform, completed.returncode, completed.stdout[-3000:],
                                           completed.stderr[-3000:])
        return completed.stdout.replace("\r\n", "\n").splitlines()


def build_runner(platform: str, folder: Path) -> Runner:
    """platform_host.c compiled for the platform (an executable, -Werror)."""
    from fmus.toolkit.native_build import fmpy_include_dir

    target = compilers.PLATFORMS[platform]
    folder.mkdir(parents=True, exist_ok=True)
    program = folder / ("platform_host.exe" if target.extension == ".dll" else "platform_host")
    compiler = compilers.find_compiler(target)
    link = ["-static-libgcc"] if target.extension == ".dll" else ["-ldl"]
    completed = subprocess.run([*compiler, *compilers.CFLAGS, "-Werror", f"-I{fmpy_include_dir()}", str(HOST_SOURCE),
                                "-o", str(program), *link], capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    if platform == "x86_64-windows":
        stub = folder / "bcryptprimitives.dll"
        completed = subprocess.run([*compiler, *compilers.CFLAGS, "-Werror", *target.link_flags, "-o", str(stub),
                                    str(WINE_BCRYPTPRIMITIVES), "-lbcrypt"], capture_output=True, text=True, timeout=300)
        assert completed.returncode == 0, completed.stderr
    return Runner(platform, program, folder)


def fmu_binary(fmu: Path, platform: str, folder: Path) -> Path:
    """The FMU's binary for the platform, extracted into folder (the FMU is unpacked whole,
    as a tool does, so that a binary finds what sits beside it)."""
    from fmpy import read_model_description

    description = read_model_description(str(fmu), validate=False)
    target = compilers.PLATFORMS[platform]
    identifier = description.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder / "binaries" / target.folder(description.fmiVersion) / f"{identifier}{target.extension}"


def fmu_spec(runner: Runner, fmu: Path, folder: Path) -> str:
    """The job file's "V LIBRARY TOKEN RESOURCES" of an FMU for the runner's platform
    (FMI 2.0 gets its resources as a file URI, FMI 3.0 as a path with a separator at the end)."""
    from fmpy import read_model_description

    description = read_model_description(str(fmu), validate=False)
    version = description.fmiVersion[0]
    token = description.guid if version == "2" else description.instantiationToken
    library = runner.path(fmu_binary(fmu, runner.platform, folder))
    resources = runner.path(folder / "resources")
    if version == "2":
        resources = "file:///" + resources.replace("\\", "/").lstrip("/") + "/"
    else:
        resources += "\\" if runner.platform == "x86_64-windows" else "/"
    return f"{version} {library} {token} {resources}"
