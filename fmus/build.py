"""Build the project's FMUs with pythonfmu, then add what pythonfmu leaves out.

Each FMU is staged in a temporary folder with module names of its own
(``<prefix>_...``), built by pythonfmu's ``FmuBuilder``, and post-processed:

* pythonfmu's own package moves to ``resources/<prefix>_pythonfmu`` so two FMUs in one
  interpreter never share a module (see ``fmus/support.py``);
* ``ModelStructure/InitialUnknowns`` is filled in (pythonfmu leaves it empty, which
  ``fmpy validate`` reports);
* the Linux binary's exit hook is disarmed (see :func:`disarm_exit_hook`): as shipped,
  it frees pythonfmu's interpreter state twice when the host process exits; and a
  failed step is reported as fmi2Error (see :func:`report_step_failures_as_errors`);
* the FMU's readme goes to ``documentation/`` and its reference results (if any) to
  ``extra/org.fmi-standard.fmi-ls-ref/`` (``<Model>_ref.csv``, ``<Model>_ref.opt``, and
  the same under ``non_adaptive/``).
"""

from __future__ import annotations

import shutil
import struct
import sys
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree

__all__ = ["FMU_FOLDER", "FmuRecipe", "RECIPES", "build_fmu", "build_all"]

FMU_FOLDER = Path(__file__).resolve().parent
CONTROLLER_PACKAGE = FMU_FOLDER.parent / "controller"
REFERENCE_LAYER = "extra/org.fmi-standard.fmi-ls-ref"
LS_REF_MANIFEST = """<?xml version="1.0" encoding="UTF-8"?>
<fmiReferences xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"
    fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"
    fmi-ls:fmi-ls-version="1.0.0-alpha.1"
    fmi-ls:fmi-ls-description="Reference results of the tora-cosim default closed-loop scenario
    (ToraClosedLoop, 30 s at 1 ms, Gauss-Seidel): MODEL_ref.csv/.opt adaptive (the FMU defaults),
    non_adaptive/MODEL_ref.csv/.opt with controller.adaptive = false."/>
"""


#: The script pythonfmu 0.7 executes (again, in the module's namespace) for every
#: instance.  Executed that way, every class it defines stays alive for good (about
#: 20 kB per instance), and the namespace loses one reference per instance that was
#: never taken (with nothing else holding it, the second instance crashes the host).
#: So the class is defined once, in its own module, and the script balances the books.
ENTRY_SCRIPT = '''"""Entry script of {model}.fmu; the slave class is defined in {module}.

pythonfmu executes this file again for every instance and then releases this
module's namespace once more than it acquired it: each execution adds the
reference that release takes away.
"""

from {module} import {model}  # noqa: F401

globals().setdefault("_references_for_pythonfmu", []).append(globals())
'''


@dataclass(frozen=True)
class FmuRecipe:
    """What goes into one FMU: its folder under fmus/, slave script, private modules."""

    model_name: str
    prefix: str
    modules: tuple[str, ...] = ()
    packages: dict[str, Path] = field(default_factory=dict)
    #: pythonfmu model options; both our slaves save and restore their full state.
    options: dict[str, bool] = field(
        default_factory=lambda: {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
    )

    @property
    def folder(self) -> Path:
        return FMU_FOLDER / self.model_name

    @property
    def slave_module(self) -> Path:
        """The module with the slave class (imported once per process)."""
        return self.folder / f"{self.prefix}_slave.py"

    @property
    def entry_name(self) -> str:
        """The script pythonfmu executes for every instance: one import line."""
        return f"{self.prefix}_fmu"


RECIPES: dict[str, FmuRecipe] = {
    "ToraPlant": FmuRecipe(
        "ToraPlant",
        "toraplant",
        modules=("toraplant_physics.py",),
    ),
    "SsgfptController": FmuRecipe(
        "SsgfptController",
        "ssgfptcontroller",
        packages={"ssgfptcontroller_law": CONTROLLER_PACKAGE},
    ),
}


def build_all(out_dir: Path, native: bool = True) -> dict[str, Path]:
    """Build every FMU of the project into out_dir; returns model name -> path.

    The native FMUs (ToraPlantNative.fmu, SsgfptControllerNative.fmu: C) need a C
    compiler; without one they are left out with a warning, since nothing else
    depends on them.
    """
    from .native_build import CompilerNotFound, build_native_plant
    from .native_controller import MODEL_IDENTIFIER as NATIVE_CONTROLLER
    from .native_controller import build_native_controller

    built = {name: build_fmu(recipe, out_dir) for name, recipe in RECIPES.items()}
    if native:
        for name, build in (("ToraPlantNative", build_native_plant), (NATIVE_CONTROLLER, build_native_controller)):
            try:
                built[name] = build(Path(out_dir))
            except CompilerNotFound as error:
                warnings.warn(f"{name}.fmu not built: {error}", stacklevel=2)
    return built


def build_fmu(recipe: FmuRecipe, out_dir: Path) -> Path:
    """Stage, build and post-process one FMU; returns the path of the .fmu."""
    import pythonfmu  # build-time dependency only
    from pythonfmu import FmuBuilder

    binaries = Path(pythonfmu.__file__).parent / "resources" / "binaries"
    if not binaries.is_dir():
        # A pythonfmu FMU loaded into this process puts its private copy of
        # pythonfmu (without binaries) on sys.path.
        raise RuntimeError(
            f"pythonfmu was imported from {Path(pythonfmu.__file__).parent}, which has no binaries "
            "(an FMU's embedded copy?): build the FMUs in a fresh process"
        )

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
            script.write_text(ENTRY_SCRIPT.format(model=recipe.model_name, module=recipe.slave_module.stem))
            shutil.copy2(recipe.slave_module, staging / recipe.slave_module.name)
            project_files = [staging / recipe.slave_module.name]
            for module in recipe.modules:
                shutil.copy2(recipe.folder / module, staging / module)
                project_files.append(staging / module)
            support = staging / f"{recipe.prefix}_support.py"
            shutil.copy2(FMU_FOLDER / "support.py", support)
            project_files.append(support)
            for name, source in recipe.packages.items():
                shutil.copytree(source, staging / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
                project_files.append(staging / name)
            raw = Path(tmp) / f"{recipe.model_name}.fmu"
            FmuBuilder.build_FMU(script, dest=raw, project_files=project_files, **recipe.options)
            target = out_dir / f"{recipe.model_name}.fmu"
            _post_process(raw, target, recipe)
    finally:
        # pythonfmu imports the slave script into this process and leaves its folder
        # on sys.path; a stale module would shadow the FMU's own copy later on.
        for name in set(sys.modules) - modules_before:
            del sys.modules[name]
        sys.modules.update(loaded)
        sys.path[:] = path_before
    return target


def _post_process(raw: Path, target: Path, recipe: FmuRecipe) -> None:
    private = f"resources/{recipe.prefix}_pythonfmu/"
    partial = target.with_suffix(".fmu.part")
    # Level 1: nearly the size of the default level at a fifth of the time (the
    # reference CSVs are most of the bytes).
    with zipfile.ZipFile(raw) as source, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as sink:
        for item in source.infolist():
            data = source.read(item)
            name = item.filename
            if name.startswith("resources/pythonfmu/"):
                name = private + name[len("resources/pythonfmu/"):]
            elif name == "modelDescription.xml":
                data = complete_model_structure(data)
            elif name.startswith("binaries/linux64/") and name.endswith(".so"):
                data = report_step_failures_as_errors(disarm_exit_hook(data))
            sink.writestr(name, data)
        readme = recipe.folder / "README.md"
        if readme.exists():
            sink.write(readme, "documentation/README.md")
        references = [
            path
            for folder in (recipe.folder, recipe.folder / "non_adaptive")
            for path in (folder / f"{recipe.model_name}_ref.csv", folder / f"{recipe.model_name}_ref.opt")
            if path.exists()
        ]
        if references:
            sink.writestr(f"{REFERENCE_LAYER}/fmi-ls-manifest.xml", LS_REF_MANIFEST)
            for path in references:
                sink.write(path, f"{REFERENCE_LAYER}/{path.relative_to(recipe.folder).as_posix()}")
    partial.replace(target)


def complete_model_structure(xml: bytes) -> bytes:
    """Add ModelStructure/InitialUnknowns: outputs not 'exact' and calculated parameters.

    That is the set FMI 2.0 (section 2.2.8) requires for a co-simulation FMU and
    ``fmpy validate`` checks; no dependencies attribute means 'depends on all'.
    """
    root = ElementTree.fromstring(xml)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    unknowns = [
        index
        for index, variable in enumerate(variables, start=1)
        if (variable.get("causality") == "output" and variable.get("initial", "calculated") != "exact")
        or variable.get("causality") == "calculatedParameter"
    ]
    structure = root.find("ModelStructure")
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    if unknowns:
        initial = ElementTree.SubElement(structure, "InitialUnknowns")
        for index in unknowns:
            ElementTree.SubElement(initial, "Unknown", index=str(index))
    text = ElementTree.tostring(root, encoding="unicode")
    pretty = minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")
    # minidom keeps the whitespace text nodes of the original; drop the blank lines.
    return b"\n".join(line for line in pretty.splitlines() if line.strip()) + b"\n"


def _dynamic_symbol(binary: bytes, symbol: bytes) -> tuple[int, int] | None:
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


def report_step_failures_as_errors(binary: bytes) -> bytes:
    """Make pythonfmu's fmi2DoStep return fmi2Error, not fmi2Discard, when do_step
    returns false.

    fmi2Discard tells a master it may retry with a smaller step; our slaves return
    false only when the step failed for good (a non-finite input, an integrator that
    cannot meet its tolerance), which FMI calls fmi2Error.  The patch changes the
    one ``mov $2, %eax`` in fmi2DoStep to ``mov $3, %eax``; a binary where that is not
    exactly one instruction is returned unchanged.
    """
    found = _dynamic_symbol(binary, b"fmi2DoStep")
    if found is None:
        return binary
    start, length = found
    body = binary[start : start + length]
    discard = b"\xb8\x02\x00\x00\x00"  # mov $0x2 (fmi2Discard), %eax
    if body.count(discard) != 1:
        return binary
    position = start + body.index(discard)
    patched = bytearray(binary)
    patched[position + 1] = 0x03  # fmi2Error
    return bytes(patched)


def disarm_exit_hook(binary: bytes, symbol: bytes = b"finalizePythonInterpreter") -> bytes:
    """Make pythonfmu's ``finalizePythonInterpreter`` return at once (x86-64 ``ret``).

    pythonfmu 0.7's library holds its interpreter state in a static shared_ptr and
    also resets that pointer from an ``__attribute__((destructor))`` hook.  The
    library cannot be unloaded (it has STB_GNU_UNIQUE symbols), so both run at
    process exit, the hook after the static destructor: a double free that aborts
    the host ("corrupted double-linked list") in about half of all runs.  The static
    destructor alone does the clean-up (it still finalizes an interpreter the library
    started itself, in a native host), so the hook can safely do nothing.  Binaries
    without the symbol are returned unchanged.
    """
    found = _dynamic_symbol(binary, symbol)
    if found is None:
        return binary
    patched = bytearray(binary)
    patched[found[0]] = 0xC3  # ret
    return bytes(patched)
