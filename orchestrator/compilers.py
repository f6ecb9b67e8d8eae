"""The one C compiler helper of the project: lookup, flags and error summary, per target platform.

Everything the project compiles goes through here: the C stepping kernel
(orchestrator/stepper.py, for the host) and the native FMUs (fmus/toolkit/native_build.py,
for every platform of :data:`PLATFORMS` whose compiler is on the machine).  Three
targets, each with the FMI 2.0 and FMI 3.0 names of its binaries folder:

* ``x86_64-linux``: the host's compiler (``cc`` argument, else ``$CC``, else ``cc``);
* ``x86_64-windows``: ``x86_64-w64-mingw32-gcc`` (Debian ``gcc-mingw-w64-x86-64``),
  linked with ``-static-libgcc`` so that a DLL needs no DLL beyond Windows' own;
* ``aarch64-linux``: ``aarch64-linux-gnu-gcc`` (Debian ``gcc-aarch64-linux-gnu``).

A cross compiler can be named by ``ORCHESTRATOR_CC_<TUPLE>`` (e.g.
``ORCHESTRATOR_CC_X86_64_WINDOWS``).  Every target compiles with ``-ffp-contract=off``:
no fused multiply-add where the target has one, so that a result does not depend on
the compiler's choice.  (GCC in ISO C mode, ``-std=c99``, does not contract either; in
GNU mode, or with clang, it does, and the aarch64 plant then leaves x86-64's results
in the 9th digit over 5 s of an unstable open-loop run.)
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from .environment import COMPILER_VARIABLE_PREFIX

__all__ = [
    "CFLAGS",
    "CompileFailed",
    "CompilerError",
    "CompilerNotFound",
    "HOST_PLATFORM",
    "PLATFORMS",
    "Platform",
    "compile_shared",
    "compiler_errors",
    "find_compiler",
    "shared_library_command",
    "platform_named",
    "select_platforms",
]

#: Every target: C99, optimised, warnings on, and no FMA contraction (see the module text).
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra")


class CompilerError(RuntimeError):
    """A compile cannot be done; the message says why in one line (or a few)."""


class CompilerNotFound(CompilerError):
    """The compiler of a target platform is not on this machine."""


class CompileFailed(CompilerError):
    """The compiler ran and failed; the message has its error lines."""


@dataclass(frozen=True)
class Platform:
    """One target: its FMI 3.0 platform tuple, its FMI 2.0 binaries folder, how to
    find its compiler and how to link a shared library for it."""

    tuple: str  # FMI 3.0 platform tuple, e.g. "x86_64-windows"
    fmi2_folder: str  # FMI 2.0 binaries folder, e.g. "win64"
    compiler: str  # the command looked up on PATH (the host's: cc or $CC)
    package: str  # the Debian package that has the compiler
    extension: str  # of a shared library: ".so" or ".dll"
    link_flags: tuple[str, ...]

    def folder(self, fmi_version: str) -> str:
        """The binaries/ folder of this platform in an FMU of that FMI version."""
        return self.fmi2_folder if fmi_version.startswith("2") else self.tuple

    @property
    def variable(self) -> str:
        """The environment variable that may name this platform's compiler."""
        return COMPILER_VARIABLE_PREFIX + re.sub(r"\W", "_", self.tuple).upper()


#: FMI 2.0.4 (section 2.3, "FMU Distribution") standardises win32/win64, linux32/linux64
#: and darwin32/darwin64 and says: "For any other platforms the platform tuples defined in
#: the FMI 3.0 Specification ... should be used", so aarch64 Linux is ``aarch64-linux``
#: in FMI 2.0 too.
PLATFORMS: dict[str, Platform] = {
    p.tuple: p
    for p in (
        Platform("x86_64-linux", "linux64", "cc", "gcc", ".so", ("-shared", "-fPIC")),
        Platform("x86_64-windows", "win64", "x86_64-w64-mingw32-gcc", "gcc-mingw-w64-x86-64", ".dll",
                 ("-shared", "-static-libgcc")),
        Platform("aarch64-linux", "aarch64-linux", "aarch64-linux-gnu-gcc", "gcc-aarch64-linux-gnu", ".so",
                 ("-shared", "-fPIC")),
    )
}
HOST_PLATFORM = PLATFORMS["x86_64-linux"]


def platform_named(name: str) -> Platform:
    """A platform by its FMI 3.0 tuple or its FMI 2.0 folder name (e.g. ``win64``)."""
    for platform in PLATFORMS.values():
        if name in (platform.tuple, platform.fmi2_folder):
            return platform
    known = ", ".join(PLATFORMS)
    raise CompilerError(f"unknown platform {name!r} (known: {known})")


def find_compiler(platform: Platform = HOST_PLATFORM, cc: str | None = None, needed_by: str = "") -> list[str]:
    """The compiler command of a platform (it may carry arguments, e.g. 'ccache gcc').

    The host's: ``cc``, else ``$CC``, else ``cc``; a cross target's: ``cc``, else its
    ``ORCHESTRATOR_CC_<TUPLE>``, else its Debian compiler.  Raises CompilerNotFound
    with one line that names what is missing and the package that has it."""
    fallback = os.environ.get("CC") if platform is HOST_PLATFORM else os.environ.get(platform.variable)
    text = cc if cc is not None else fallback or platform.compiler
    command = shlex.split(text)
    resolved = shutil.which(command[0]) if command else None
    if resolved is None:
        who = f"; {needed_by} needs one" if needed_by else ""
        raise CompilerNotFound(f"no C compiler for {platform.tuple}: {text!r} not found{who} "
                               f"(install {platform.package}, or set {'CC' if platform is HOST_PLATFORM else platform.variable})")
    return [resolved, *command[1:]]


def compiler_errors(stderr: str) -> str:
    """The compiler's error lines (up to three), else its last line: a one-line summary."""
    lines = stderr.strip().splitlines()
    errors = [line.strip() for line in lines if re.search(r"\berror\b", line, re.IGNORECASE)]
    return "; ".join(errors[:3]) if errors else (lines[-1].strip() if lines else "no message")


def shared_library_command(platform: Platform, compiler: Sequence[str], sources: Iterable[Path], output: Path,
                           include_dirs: Iterable[Path] = (), defines: dict[str, str] | None = None,
                           libraries: Sequence[str] = ("-lm",), extra_flags: Sequence[str] = ()) -> list[str]:
    """The compiler call that makes a shared library for the platform."""
    return [
        *compiler, *CFLAGS, *extra_flags, *platform.link_flags,
        *(f"-I{folder}" for folder in include_dirs),
        *(f"-D{name}={value}" for name, value in (defines or {}).items()),
        "-o", str(output), *(str(path) for path in sources), *libraries,
    ]


def compile_shared(platform: Platform, sources: Iterable[Path], output: Path, include_dirs: Iterable[Path] = (),
                   defines: dict[str, str] | None = None, cc: str | None = None, what: str = "",
                   libraries: Sequence[str] = ("-lm",), extra_flags: Sequence[str] = (), timeout: float = 300) -> None:
    """Compile ``sources`` into the shared library ``output`` for the platform.

    Raises CompilerNotFound (no compiler) or CompileFailed (its error lines, one line)."""
    sources = [Path(path) for path in sources]
    what = what or " ".join(path.name for path in sources)
    compiler = find_compiler(platform, cc, what)
    command = shared_library_command(platform, compiler, sources, output, include_dirs, defines, libraries, extra_flags)
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise CompilerNotFound(f"cannot run the C compiler {compiler[0]!r} for {platform.tuple}: {error}") from None
    if result.returncode != 0:
        raise CompileFailed(f"compiling {what} for {platform.tuple} with {shlex.join(compiler)} failed: "
                            f"{compiler_errors(result.stderr)}")


@dataclass(frozen=True)
class PlatformChoice:
    """The platforms a build compiles for, and those it leaves out with the reason."""

    targets: tuple[Platform, ...]
    skipped: dict[str, str]


def select_platforms(required: Sequence[str] | None = None, cc: str | None = None) -> PlatformChoice:
    """The platforms to build for.

    Without ``required``: the host always (its compiler is needed), and every cross
    target whose compiler is here; the others are skipped with the reason.  With
    ``required`` (tuples or FMI 2.0 names): exactly those, and a missing compiler is
    CompilerNotFound, one line."""
    if required:
        wanted = [platform_named(name) for name in required]
        for platform in wanted:
            find_compiler(platform, cc if platform is HOST_PLATFORM else None, f"--platforms {platform.tuple}")
        targets = tuple(p for p in PLATFORMS.values() if p in wanted)  # in the table's order
        return PlatformChoice(targets, {p.tuple: "not in --platforms" for p in PLATFORMS.values() if p not in wanted})
    targets, skipped = [], {}
    for platform in PLATFORMS.values():
        if platform is HOST_PLATFORM:
            targets.append(platform)  # a missing host compiler is for the caller to report
            continue
        try:
            find_compiler(platform)
        except CompilerNotFound:
            skipped[platform.tuple] = f"no {platform.compiler} (Debian {platform.package})"
        else:
            targets.append(platform)
    return PlatformChoice(tuple(targets), skipped)
