"""Every workaround for pythonfmu that runs at build time, in one place.

tora-cosim supports exactly pythonfmu 0.7.0 (pinned in pyproject.toml).  The
workarounds below rely on that release's Python sources and on the bytes of its
shipped Linux library (``pythonfmu/resources/binaries/linux64/libpythonfmu-export.so``,
built from ``pythonfmu/pythonfmu-export/src/`` of NTNU-IHB/PythonFMU), so
:func:`check_installed` refuses any other release before anything is built, with one
line naming the version found and the one supported (:class:`PythonfmuMismatch`).

Here, applied by ``fmus/build.py``:

* :func:`loader_shim` - our C library in front of pythonfmu's: pythonfmu FMUs load
  in native (C/C++) hosts, a failed step is fmi2Error, no call reaches an instance
  after fmi2Fatal (``fmus/toolkit/pythonfmu_shim/shim.c``);
* :func:`disarm_exit_hook` - the double free at process exit;
* :data:`ENTRY_SCRIPT` - the reference pythonfmu releases once per instance;
* :func:`private_resource_name` - pythonfmu inside each FMU under a name of its own;
* :func:`complete_model_structure` - the empty ``ModelStructure/InitialUnknowns``;
* :func:`platform_binaries` - only the Linux binaries go into the FMU.

Workarounds that cannot live here, because they must run inside the FMU (the build
stages ``fmus/toolkit/pythonfmu_runtime.py`` into each one) or in the generic master (``orchestrator/``
never imports ``fmus/``); each one's docstring names the defect:

* ``fmus/toolkit/pythonfmu_runtime.py``: the import of pythonfmu under the FMU's private name; the
  stderr copy of warnings and errors (``report``: pythonfmu passes the slave's log
  messages on only when the host turned debug logging on); ``refuse`` raises because
  a slave cannot return fmi2Error from pythonfmu, only raise (-> fmi2Fatal);
* ``orchestrator/fmu_slave.py``: no fmi2FreeInstance and no other call after
  fmi2Fatal (``FmuSlave.free``, ``read_outputs``); the FMU extracted once per content
  and process (``extracted``: pythonfmu's library can never be unloaded); repeated
  resource folders dropped from ``sys.path`` (``_forget_repeated_resource_paths``:
  pythonfmu inserts the folder again at every instantiation).
"""

from __future__ import annotations

import hashlib
import os
import struct
import sysconfig
import tempfile
import warnings
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree

from .model_structure import write_log_categories, write_model_structure
from .units import pretty_xml

__all__ = [
    "ENTRY_SCRIPT",
    "FmuBuildError",
    "LIBPYTHON_VARIABLE",
    "LINUX_LIBRARY_SHA256",
    "PythonfmuMismatch",
    "ShimBuildError",
    "SUPPORTED_VERSION",
    "check_installed",
    "check_library",
    "complete_model_structure",
    "disarm_exit_hook",
    "dynamic_symbol",
    "libpython_path",
    "loader_shim",
    "platform_binaries",
    "private_resource_name",
]

SUPPORTED_VERSION = "0.7.0"
#: The Linux library of the pythonfmu 0.7.0 wheel from PyPI, relative to the package.
LINUX_LIBRARY = PurePosixPath("resources/binaries/linux64/libpythonfmu-export.so")
LINUX_LIBRARY_SHA256 = "4be156a552c16f30eb4395805c59855d8d4086056d0f165442565f6c5fbac0c9"
#: The environment variable that tells the loader shim where libpython is.
LIBPYTHON_VARIABLE = "TORA_COSIM_LIBPYTHON"
SHIM_FOLDER = Path(__file__).resolve().parent / "pythonfmu_shim"
#: The shim's C files: the forwarding library, its resource location and its logging.
SHIM_SOURCES = tuple(SHIM_FOLDER / name for name in ("shim.c", "location.c", "logging.c"))
#: Beyond orchestrator/compilers.py's CFLAGS (the shim is for the host, Linux, only).
SHIM_CFLAGS = ("-Werror=implicit-function-declaration",)
SHIM_LIBS = ("-ldl", "-pthread")


class FmuBuildError(RuntimeError):
    """The FMUs cannot be built; the message says why in one line."""


class PythonfmuMismatch(FmuBuildError):
    """The installed pythonfmu is not the release these workarounds were written for."""


class ShimBuildError(FmuBuildError):
    """The loader shim cannot be compiled (no C compiler, or it failed)."""


def check_installed() -> Path:
    """The installed pythonfmu's package folder, once it is known to be 0.7.0 as shipped.

    Raises PythonfmuMismatch (one line) for another release or another Linux library,
    and FmuBuildError for a copy without binaries (an FMU's embedded copy, put on
    sys.path by a pythonfmu FMU loaded into this process).
    """
    import pythonfmu

    folder = Path(pythonfmu.__file__).resolve().parent
    version = getattr(pythonfmu, "__version__", "of unknown version")
    library = folder / LINUX_LIBRARY
    if not library.parent.parent.is_dir() and version == SUPPORTED_VERSION:
        raise FmuBuildError(
            f"pythonfmu was imported from {folder}, which has no binaries (an FMU's embedded copy?): "
            "build the FMUs in a fresh process"
        )
    if not library.is_file():
        raise PythonfmuMismatch(
            f"pythonfmu {version} ({folder}) has no {LINUX_LIBRARY}; tora-cosim supports pythonfmu "
            f"{SUPPORTED_VERSION} (pip install pythonfmu=={SUPPORTED_VERSION})"
        )
    check_library(library.read_bytes(), version)
    return folder


def check_library(binary: bytes, version: str) -> None:
    """Refuse a Linux library other than pythonfmu 0.7.0's: the byte patches and the
    shim's assumptions were checked against that one binary only."""
    digest = hashlib.sha256(binary).hexdigest()
    if digest == LINUX_LIBRARY_SHA256:
        return
    if version == SUPPORTED_VERSION:
        raise PythonfmuMismatch(
            f"pythonfmu {version} is installed, but its Linux library is not the one of the PyPI wheel "
            f"(SHA-256 {digest[:16]}..., expected {LINUX_LIBRARY_SHA256[:16]}...); tora-cosim supports "
            f"pythonfmu {SUPPORTED_VERSION} as published (pip install --force-reinstall pythonfmu=={SUPPORTED_VERSION})"
        )
    raise PythonfmuMismatch(
        f"pythonfmu {version} is installed; tora-cosim supports pythonfmu {SUPPORTED_VERSION} only "
        f"(pip install pythonfmu=={SUPPORTED_VERSION})"
    )


#: The script pythonfmu 0.7 executes (again, in the module's namespace) for every
#: instance.  Executed that way, every class it defines stays alive for good (about
#: 20 kB per instance), and the namespace loses one reference per instance that was
#: never taken (with nothing else holding it, the second instance crashes the host).
#: Upstream: the instance constructor in ``PySlaveInstance.cpp``
#: (pythonfmu/pythonfmu-export/src/pythonfmu/), which loads the module named in
#: ``resources/slavemodule.txt`` for every instance (the missing reference was
#: observed, not traced to one line).  So the class is defined once, in its own
#: module, and the script balances the books.
ENTRY_SCRIPT = '''"""Entry script of {model}.fmu; the slave class is defined in {module}.

pythonfmu executes this file again for every instance and then releases this
module's namespace once more than it acquired it: each execution adds the
reference that release takes away.
"""

from {module} import {model}  # noqa: F401

globals().setdefault("_references_for_pythonfmu", []).append(globals())
'''


def private_resource_name(name: str, prefix: str) -> str:
    """Where an archive entry goes: pythonfmu's package moves to ``<prefix>_pythonfmu``.

    pythonfmu's builder (``pythonfmu/builder.py``) copies the package into every FMU's
    ``resources/pythonfmu/`` and the library puts that folder on ``sys.path``: two FMUs
    (ours, or ours and another vendor's) in one interpreter would share whichever
    ``pythonfmu`` was imported first, of whatever release.  Under a private name each
    FMU imports its own (``fmus/toolkit/pythonfmu_runtime.py`` does the import).
    """
    public = "resources/pythonfmu/"
    return f"resources/{prefix}_pythonfmu/{name[len(public):]}" if name.startswith(public) else name


def complete_model_structure(xml: bytes, dependencies: dict[str, tuple[str, ...]] | None = None) -> bytes:
    """Rewrite ModelStructure (adding the InitialUnknowns) and LogCategories with the
    project's one writer (:mod:`fmus.toolkit.model_structure`).

    pythonfmu's builder (``pythonfmu/fmi2slave.py``, ``to_xml``) writes Outputs but
    never InitialUnknowns, which FMI 2.0 (section 2.2.8) requires for a co-simulation
    FMU; ``fmpy validate`` reports it.  No dependencies attribute means 'depends on all'.
    ``dependencies`` (output name -> the inputs it depends on) declares a direct
    feedthrough FMU's Outputs explicitly, which pythonfmu cannot write either: each
    listed output gets ``dependencies`` and ``dependenciesKind="dependent"``.
    """
    root = ElementTree.fromstring(xml)
    variables = [{"name": v.get("name"), "causality": v.get("causality", "local"), "initial": v.get("initial")}
                 for v in root.find("ModelVariables").findall("ScalarVariable")]
    for variable in variables:
        inputs = (dependencies or {}).get(variable["name"])
        if inputs is not None:
            variable["dependencies"] = list(inputs)
            variable["dependenciesKind"] = ["dependent"] * len(inputs)
    unknown = set(dependencies or {}) - {v["name"] for v in variables if v["causality"] == "output"}
    if unknown:
        raise FmuBuildError(f"dependencies of {sorted(unknown)}: no such output")
    write_log_categories(root)
    write_model_structure(root, variables, {}, "2.0")
    return pretty_xml(root)


def dynamic_symbol(binary: bytes, symbol: bytes) -> tuple[int, int] | None:
    """(file offset, size) of a dynamic symbol's code in a little-endian x86-64 ELF64."""
    if binary[:4] != b"\x7fELF" or binary[4] != 2 or binary[5] != 1 or struct.unpack_from("<H", binary, 18)[0] != 62:
        return None
    shoff, = struct.unpack_from("<Q", binary, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", binary, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", binary, shoff + i * shentsize) for i in range(shnum)]
    for _, kind, _, _, offset, size, link, _, _, entsize in sections:
        if kind != 11:  # SHT_DYNSYM
            continue
        strings_offset = sections[link][4]
        for entry in range(offset, offset + size, entsize or 24):
            name_offset, _, _, section_index, value, length = struct.unpack_from("<IBBHQQ", binary, entry)
            end = binary.index(b"\0", strings_offset + name_offset)
            if binary[strings_offset + name_offset : end] == symbol and 0 < section_index < len(sections):
                address, file_offset = sections[section_index][3], sections[section_index][4]
                return value - address + file_offset, length
    return None


EXIT_HOOK = b"finalizePythonInterpreter"
RET = 0xC3  # x86-64 'ret'


def disarm_exit_hook(binary: bytes) -> bytes:
    """Make pythonfmu's ``finalizePythonInterpreter`` return at once (x86-64 ``ret``).

    pythonfmu 0.7.0's library (``PySlaveInstance.cpp``, pythonfmu/pythonfmu-export/src/
    pythonfmu/) holds its interpreter state in a static shared_ptr and also resets
    that pointer from an ``__attribute__((destructor))`` hook.  The library cannot be
    unloaded (it has STB_GNU_UNIQUE symbols), so both run at process exit, the hook
    after the static destructor: a double free that aborts the host ("corrupted
    double-linked list") in about half of all runs.  The static destructor alone
    does the clean-up (it still finalizes an interpreter the library started itself,
    in a native host), so the hook can safely do nothing.  A binary without the
    symbol raises FmuBuildError: the premise no longer holds.
    """
    found = dynamic_symbol(binary, EXIT_HOOK)
    if found is None:
        raise FmuBuildError(f"pythonfmu's Linux library has no {EXIT_HOOK.decode()}: the exit-hook patch does not apply")
    patched = bytearray(binary)
    patched[found[0]] = RET
    return bytes(patched)


def libpython_path() -> str:
    """The building interpreter's shared libpython (sysconfig LIBDIR / INSTSONAME),
    which the loader shim loads in a host without Python; '' if it has none."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    folders = [sysconfig.get_config_var("LIBDIR") or ""]
    if sysconfig.get_config_var("MULTIARCH"):
        folders.append(os.path.join(folders[0], sysconfig.get_config_var("MULTIARCH")))
    if sysconfig.get_config_var("Py_ENABLE_SHARED") and name.endswith(tuple(".so" + s for s in ("", ".1", ".1.0"))):
        for folder in folders:
            if os.path.isfile(os.path.join(folder, name)):
                return os.path.join(folder, name)
    return ""


def _c_string(text: str) -> str:
    """A C string literal for -D that holds any bytes (every byte hex-escaped)."""
    return '"' + "".join(f"\\x{byte:02x}" for byte in text.encode()) + '"'


def loader_shim(model_identifier: str, guid: str, cc: str | None = None) -> bytes:
    """Compile ``fmus/toolkit/pythonfmu_shim/`` into the FMU's ``<id>.so``.

    pythonfmu's library calls CPython without being linked to libpython
    (pythonfmu/pythonfmu-export/src/CMakeLists.txt: "on linux, dont link!"), so a
    native host that has no Python crashes or fails while loading the FMU.  The shim
    makes the interpreter available (the host's own, else libpython from
    $TORA_COSIM_LIBPYTHON or the path recorded here), then loads pythonfmu's library
    (``<id>_pythonfmu.so`` beside it) and forwards every FMI call.  It also reports a
    failed fmi2DoStep as fmi2Error (cppfmu/fmi_functions.cpp returns fmi2Discard,
    which invites a retry) and keeps calls away from an instance after fmi2Fatal.
    ``guid`` is the FMU's: pythonfmu checks none, so the shim refuses another one.
    """
    from orchestrator import compilers

    from .native_build import NativeBuildError, fmpy_include_dir

    libpython = libpython_path()
    if not libpython:
        warnings.warn(
            f"{model_identifier}.fmu: this Python ({sysconfig.get_config_var('prefix')}) has no shared libpython; "
            f"the FMU runs only in Python hosts, or where {LIBPYTHON_VARIABLE} names a libpython",
            stacklevel=2,
        )
    try:
        include = fmpy_include_dir()
    except NativeBuildError as error:
        raise ShimBuildError(f"{model_identifier}.fmu: {error}") from None
    with tempfile.TemporaryDirectory(prefix="tora-shim-") as tmp:
        binary = Path(tmp) / f"{model_identifier}.so"
        defines = {"SHIM_LIBPYTHON": _c_string(libpython), "SHIM_REAL_LIBRARY": _c_string(real_library_name(model_identifier)),
                   "SHIM_GUID": _c_string(guid), "SHIM_MODEL": _c_string(model_identifier)}
        try:
            compilers.compile_shared(compilers.HOST_PLATFORM, SHIM_SOURCES, binary, (include, SHIM_FOLDER), defines, cc,
                                     f"{model_identifier}.fmu's loader shim", SHIM_LIBS, SHIM_CFLAGS, timeout=120)
        except compilers.CompilerNotFound:
            wanted = cc if cc is not None else os.environ.get("CC") or "cc"
            raise ShimBuildError(
                f"{model_identifier}.fmu needs a C compiler for its loader shim: {wanted!r} not found "
                "(install gcc, or set CC)"
            ) from None
        except compilers.CompileFailed as error:
            raise ShimBuildError(f"{model_identifier}.fmu: the loader shim does not compile: {error}") from None
        return binary.read_bytes()


def model_guid(model_description: bytes) -> str:
    """The guid attribute of a modelDescription.xml."""
    from xml.etree import ElementTree

    guid = ElementTree.fromstring(model_description).get("guid")
    if not guid:
        raise FmuBuildError("pythonfmu wrote a modelDescription.xml without a guid")
    return guid


def real_library_name(model_identifier: str) -> str:
    """pythonfmu's library inside the FMU, beside the shim that loads it."""
    return f"{model_identifier}_pythonfmu.so"


def platform_binaries(name: str, data: bytes, model_identifier: str, guid: str,
                      cc: str | None = None) -> dict[str, bytes]:
    """The archive entries that replace pythonfmu's binary entry ``name``.

    Linux: the shim as ``<id>.so`` and pythonfmu's library, checked and with its exit
    hook disarmed, as ``<id>_pythonfmu.so``.  Other platforms (pythonfmu 0.7.0 also
    ships win64): nothing - the project has made only the Linux binary work, and a
    Windows binary without these fixes would only look supported.
    """
    if not name.startswith("binaries/linux64/"):
        return {}
    check_library(data, SUPPORTED_VERSION)
    return {
        f"binaries/linux64/{real_library_name(model_identifier)}": disarm_exit_hook(data),
        f"binaries/linux64/{model_identifier}.so": loader_shim(model_identifier, guid, cc),
    }
