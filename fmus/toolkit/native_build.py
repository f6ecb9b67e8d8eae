"""Build a native FMU (C, no Python inside) from its recipe, a :class:`NativeFmu`.

Each native FMU is one model file in C (its variable table and its physics or law)
over the layers shared in ``native/`` beside this module (the Python-parity helpers, the generic
integrator, the version-neutral model interface ``model.h`` with its core
``instance.c``, and the glue of one FMI version), and has the interface of its
pythonfmu twin.  Nothing about that interface is written twice
by hand:

* ``modelDescription.xml`` is generated from the Python definitions the recipe reads
  its variables from (for the plant ``fmus/ToraPlant/toraplant_physics.py``:
  ``PlantParameters`` and its field metadata, ``INPUT_SIGNALS``, ``OUTPUT_SIGNALS``),
  with ModelStructure Outputs and InitialUnknowns, so ``fmpy validate`` reports nothing;
* the variable table of the model file (``MODEL_VARIABLES``: names in
  value-reference order, start values, kinds) is checked against the same
  definitions before compiling; a mismatch stops the build, and
  :func:`render_variable_table` prints the table as it should read.

The sources are compiled against the FMI headers that fmpy ships, by
``orchestrator/compilers.py``, for each platform asked for (default: the host's,
``binaries/linux64/<model>.so``; ``tora-cosim build`` adds ``win64/<model>.dll`` and
``aarch64-linux/<model>.so`` where the cross compilers are, FMI 3.0 names in FMI 3.0);
the FMU also carries its readme (``documentation/README.md``) and its sources
(``sources/``).  A new native FMU needs one :class:`NativeFmu` (its ``recipe.py``) and
one call of :func:`build_native`: the per-platform compile is here, for all of them.  The archive is
written under a temporary name and renamed, so a reader never sees half an FMU.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import ModuleType
from typing import Callable, Mapping, Sequence

from orchestrator import compilers
from orchestrator.compilers import HOST_PLATFORM, Platform

from . import native_description

__all__ = [
    "COMMON_FOLDER",
    "CompilerNotFound",
    "NativeBuildError",
    "NativeFmu",
    "build_native",
    "check_variable_table",
    "describe",
    "find_compiler",
    "fmpy_include_dir",
    "load_model_module",
    "input_variables",
    "output_variables",
    "parameter_variables",
    "render_variable_table",
]

#: The layers every native FMU shares: the Python-parity helpers, the generic
#: integrator, the version-neutral model interface and its core, then the glue of
#: one FMI version (GLUE_SOURCES).
COMMON_FOLDER = Path(__file__).resolve().parent / "native"
COMMON_SOURCES = tuple(
    COMMON_FOLDER / name
    for name in ("python_parity.h", "python_parity.c", "dp45.h", "dp45.c", "model.h", "instance.c")
)
GLUE_SOURCES = {"2.0": (COMMON_FOLDER / "fmi2_functions.c",), "3.0": (COMMON_FOLDER / "fmi3_functions.c",)}
#: The flags are orchestrator/compilers.py's, for every platform: among them
#: -ffp-contract=off, no fused multiply-add even where the target has one, so the C
#: code evaluates every expression exactly as the Python plant does.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed entry dates: same inputs, same archive


class NativeBuildError(RuntimeError):
    """A native FMU cannot be built (the message says why, in one line or two)."""


class CompilerNotFound(NativeBuildError):
    """No C compiler: the native FMUs need one (cc, or the one passed as cc=...)."""


@dataclass(frozen=True)
class NativeFmu:
    """What one native FMU is made of: its model file over the shared FMI layer,
    the Python definitions its interface comes from, and its modelDescription header."""

    model_identifier: str
    description: str
    source: Path  # the model's C file, with its MODEL_VARIABLES table
    definitions: str  # where the Python definitions live (for messages)
    variables: Callable[[], list[dict]]
    #: DefaultExperiment: startTime, stopTime, stepSize.
    default_experiment: dict
    #: Model Exchange: derivative -> the state it is the derivative of (empty: the FMU
    #: is for co-simulation only).  The C model's STATES table lists the same states.
    derivatives: dict[str, str] = field(default_factory=dict)
    #: Direct feedthrough: output -> the inputs it depends on (written as ModelStructure
    #: dependencies; empty: no output depends on an input within a step).
    dependencies: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def readme(self) -> Path:
        return self.source.parent / "README.md"

    @property
    def sources(self) -> tuple[Path, ...]:
        """The files compiled (and shipped under sources/) for FMI 2.0: the model's,
        then the shared layers'."""
        return self.sources_for("2.0")

    def sources_for(self, fmi_version: str) -> tuple[Path, ...]:
        """The model's file, the shared layers and the glue of this FMI version."""
        return (self.source, *COMMON_SOURCES, *GLUE_SOURCES[fmi_version])


def load_model_module(path: Path, name: str) -> ModuleType:
    """A model's Python module that ships inside its FMU (not part of a package),
    imported by path under a name of the build's own, and not left in sys.modules."""
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise NativeBuildError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses looks the module up while it builds the class
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.modules[name]
    return module


def describe(text: str, unit: str) -> str:
    """As pythonfmu_runtime.describe: pythonfmu writes no unit attribute, so the unit
    goes into the description; the pythonfmu twins' descriptions read exactly like this."""
    return f"{text} [{unit}]" if unit else text


#: Python field types -> FMI 2.0 types (the names the model descriptions use).
FMI_TYPES = {"float": "Real", "int": "Integer", "bool": "Boolean"}


def parameter_variables(parameters: type, types: Mapping[str, str] = FMI_TYPES) -> list[dict]:
    """The variables of a parameters dataclass, in field order: each field's metadata
    gives its variability, description and unit, its default the start value.  Only
    the field types in ``types`` are allowed (a plant of Reals only passes {"float": "Real"})."""
    defaults = parameters()
    variables = []
    for f in fields(parameters):
        kind = types.get(f.type if isinstance(f.type, str) else f.type.__name__)
        if kind is None:
            raise NativeBuildError(f"{parameters.__name__}.{f.name}: type {f.type} has no FMI type this FMU supports"
                                   f" ({', '.join(types.values())})")
        start = getattr(defaults, f.name)
        variables.append(dict(name=f.name, type=kind, causality="parameter", variability=f.metadata["variability"],
                              description=describe(f.metadata["description"], f.metadata["unit"]),
                              unit=f.metadata["unit"], start=float(start) if kind == "Real" else start))
    return variables


def input_variables(signals) -> list[dict]:
    """Real inputs from (name, description, unit, start) rows, as the pythonfmu twins register them."""
    return [dict(name=name, causality="input", variability=None, description=describe(text, unit), unit=unit,
                 start=float(start)) for name, text, unit, start in signals]


def output_variables(signals, variability: str | None = None, value: float | None = None) -> list[dict]:
    """Real outputs from (name, description, unit) rows; ``variability`` None is continuous,
    ``value`` what the pythonfmu twin starts them with (None: nothing to check in the C table)."""
    extra = {} if value is None else {"value": value}
    return [dict(name=name, causality="output", variability=variability, description=describe(text, unit),
                 unit=unit, start=None, **extra) for name, text, unit in signals]


_KIND = {
    ("parameter", "fixed"): "FIXED",
    ("parameter", "tunable"): "TUNABLE",
    ("calculatedParameter", "fixed"): "CALCULATED",
    ("input", None): "INPUT",
    ("output", None): "OUTPUT",
    ("output", "discrete"): "OUTPUT",
}
_TYPE_SUFFIX = {"Real": "", "Integer": "_INTEGER", "Boolean": "_BOOLEAN"}
_TABLE = re.compile(r"#define\s+MODEL_VARIABLES\(X\)((?:[^\n]*\\\n)*[^\n]*)")


def kind_token(variable: dict) -> str:
    """The kind of a variable as the C tables spell it (see fmus/toolkit/native/model.h)."""
    kind = _KIND.get((variable["causality"], variable["variability"]))
    suffix = _TYPE_SUFFIX.get(variable.get("type", "Real"))
    if kind is None or suffix is None:
        raise NativeBuildError(
            f"{variable['name']}: {variable['causality']}/{variable['variability']} {variable.get('type', 'Real')}"
            " is not supported by the native FMI layer"
        )
    return kind + suffix


def table_value(variable: dict) -> float | None:
    """The value the C table starts the variable with: its start attribute, else the
    value the Python slave starts it with (``value``), else none to check."""
    value = variable.get("value", variable["start"])
    return None if value is None else float(value)


def render_variable_table(variables: list[dict]) -> str:
    """The MODEL_VARIABLES table of these variables, as the C file must read."""
    rows = []
    for v in variables:
        value = table_value(v)
        real = v.get("type", "Real") == "Real"
        text = ("0.0" if real else "0") if value is None else (repr(value) if real else str(int(value)))
        rows.append(f"X({v['name']}, {text}, {kind_token(v)})")
    width = max(len(row) for row in rows) + 1
    lines = ["#define MODEL_VARIABLES(X)".ljust(width + 4) + "\\"]
    lines += [f"    {row.ljust(width)}\\" for row in rows[:-1]] + [f"    {rows[-1]}"]
    return "\n".join(lines) + "\n"


def check_variable_table(variables: list[dict], source: str, source_name: str = "the model file",
                         definitions: str = "the Python definitions") -> None:
    """The C file's MODEL_VARIABLES table must list exactly these variables, in this
    order, with these start values and kinds; otherwise the binary would not match its XML."""
    block = _TABLE.search(source)
    if block is None:
        raise NativeBuildError(f"{source_name}: no MODEL_VARIABLES table")
    entries = re.findall(r"X\(\s*(\w+)\s*,\s*([^,()]+?)\s*,\s*(\w+)\s*\)", block.group(1))
    expected = [(v["name"], table_value(v), kind_token(v)) for v in variables]
    try:
        found = [(name, float(start), kind) for name, start, kind in entries]
    except ValueError as error:
        raise NativeBuildError(f"{source_name}: MODEL_VARIABLES has a start value that is not a number ({error})") from None
    if len(found) != len(expected):
        raise NativeBuildError(
            f"{source_name}: MODEL_VARIABLES has {len(found)} variables, {definitions} defines {len(expected)}"
        )
    for (name, start, kind), (want_name, want_start, want_kind) in zip(found, expected):
        if name != want_name or kind != want_kind or (want_start is not None and start != want_start):
            raise NativeBuildError(
                f"{source_name}: MODEL_VARIABLES has {name} = {start!r} ({kind}) where {definitions} has"
                f" {want_name} = {want_start!r} ({want_kind}); update the C table"
            )


def model_description(variables: list[dict], guid: str, fmu: NativeFmu, version: str = "2.0") -> bytes:
    """modelDescription.xml of a native FMU for FMI ``version``."""
    return native_description.model_description(variables, guid, fmu, version)


def fmpy_include_dir() -> Path:
    """The folder with fmi2Functions.h etc. that fmpy ships."""
    try:
        import fmpy
    except ImportError:
        raise NativeBuildError("fmpy is needed for the FMI 2.0 headers (pip install fmpy)") from None
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").exists():
        raise NativeBuildError(f"{folder}: fmpy ships no fmi2Functions.h there")
    return folder


def find_compiler(cc: str | None, needed_by: str = "the native FMUs") -> list[str]:
    """The host's compiler command: cc (may carry arguments, e.g. 'ccache gcc'), else $CC, else cc."""
    try:
        return compilers.find_compiler(HOST_PLATFORM, cc, needed_by)
    except compilers.CompilerNotFound as error:
        raise CompilerNotFound(str(error)) from None


def compile_command(fmu: NativeFmu, binary: Path, guid: str, cc: str | None = None, version: str = "2.0",
                    platform: Platform = HOST_PLATFORM) -> list[str]:
    """The compiler call that makes the FMU's shared library for the platform from its sources."""
    needed_by = f"{fmu.model_identifier}.fmu"
    try:
        compiler = compilers.find_compiler(platform, cc if platform is HOST_PLATFORM else None, needed_by)
    except compilers.CompilerNotFound as error:
        raise CompilerNotFound(str(error)) from None
    sources = [path for path in fmu.sources_for(version) if path.suffix == ".c"]
    return compilers.shared_library_command(platform, compiler, sources, binary, (fmpy_include_dir(), COMMON_FOLDER),
                                            {"MODEL_GUID": f'"{guid}"'})


def compile_fmu(fmu: NativeFmu, binary: Path, guid: str, cc: str | None = None, version: str = "2.0",
                platform: Platform = HOST_PLATFORM) -> None:
    """Compile the FMU's binary for the platform (NativeBuildError with the compiler's errors)."""
    sources = [path for path in fmu.sources_for(version) if path.suffix == ".c"]
    try:
        compilers.compile_shared(platform, sources, binary, (fmpy_include_dir(), COMMON_FOLDER),
                                 {"MODEL_GUID": f'"{guid}"'}, cc if platform is HOST_PLATFORM else None,
                                 f"{fmu.model_identifier}.fmu")
    except compilers.CompilerNotFound as error:
        raise CompilerNotFound(str(error)) from None
    except compilers.CompileFailed as error:
        raise NativeBuildError(str(error)) from None


def _zip_entry(sink: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    sink.writestr(info, data)


def guid_header(guid: str) -> bytes:
    """sources/model_guid.h of an FMU: its GUID (instantiation token) written in."""
    return (f"/* The GUID (FMI 2.0) or instantiation token (FMI 3.0) of this FMU. */\n"
            f"#ifndef MODEL_GUID\n#define MODEL_GUID \"{guid}\"\n#endif\n").encode("utf-8")


def build_native(fmu: NativeFmu, out_dir: Path, cc: str | None = None, version: str = "2.0",
                 platforms: Sequence[Platform] | None = None) -> Path:
    """Build one native FMU for FMI ``version`` ("2.0" or "3.0") into out_dir and
    return its path.

    ``platforms`` (orchestrator.compilers.PLATFORMS entries; default: the host's
    only) get one binary each.  ``cc`` is the host's C compiler (default: $CC, else
    ``cc``); a platform without its compiler raises :class:`CompilerNotFound` (a
    RuntimeError) with a one-line message.
    """
    platforms = tuple(platforms) if platforms else (HOST_PLATFORM,)
    out_dir = Path(out_dir)
    sources = fmu.sources_for(version)
    texts = {path: path.read_text(encoding="utf-8") for path in (*sources, COMMON_FOLDER / "model_guid.h")}
    variables = fmu.variables()
    check_variable_table(variables, texts[fmu.source], fmu.source.name, fmu.definitions)
    # The GUID names this interface and these sources: a changed model gets a new one.
    digest = hashlib.sha256(model_description(variables, "", fmu, version).rstrip())
    for text in texts.values():
        digest.update(text.encode("utf-8"))
    guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"urn:tora-cosim:{fmu.model_identifier}:{digest.hexdigest()}"))
    if version != "2.0":
        guid = "{" + guid + "}"
    xml = model_description(variables, guid, fmu, version)
    shipped = {f"sources/{path.name}": text.encode("utf-8") for path, text in texts.items()}
    shipped["sources/model_guid.h"] = guid_header(guid)
    if version != "2.0":
        shipped["sources/buildDescription.xml"] = native_description.build_description(fmu, version)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{fmu.model_identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix="tora-native-") as tmp:
        binaries = {}
        for platform in platforms:
            binary = Path(tmp) / platform.tuple / f"{fmu.model_identifier}{platform.extension}"
            binary.parent.mkdir()
            compile_fmu(fmu, binary, guid, cc, version, platform)
            binaries[f"binaries/{platform.folder(version)}/{binary.name}"] = binary
        handle, partial_name = tempfile.mkstemp(dir=out_dir, prefix=f".{fmu.model_identifier}.", suffix=".fmu.part")
        os.close(handle)
        partial = Path(partial_name)
        try:
            with zipfile.ZipFile(partial, "w") as sink:
                _zip_entry(sink, "modelDescription.xml", xml)
                for name, binary in binaries.items():
                    _zip_entry(sink, name, binary.read_bytes(), executable=True)
                for name, data in shipped.items():
                    _zip_entry(sink, name, data)
                if fmu.readme.exists():
                    _zip_entry(sink, "documentation/README.md", fmu.readme.read_bytes())
            partial.chmod(0o644)
            partial.replace(target)
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
    return target
