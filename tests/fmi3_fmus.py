"""Small test FMUs for the FMI 3.0 master: tests/data/fmi3_probe.c built as FMI 3.0 and
as FMI 2.0 (the same numbers from the same source), with hand-written model
descriptions, plus FMI 3.0 variants the master must refuse (clocks, Scheduled
Execution only, model exchange only)."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "data" / "fmi3_probe.c"

#: (name, vr, type, causality, variability, start) as in fmi3_probe.c
VARIABLES = [
    ("time", 0, "Float64", "independent", "continuous", None),
    ("u", 1, "Float64", "input", "continuous", "0"),
    ("k", 2, "Float64", "parameter", "tunable", "2"),
    ("y", 3, "Float64", "output", "continuous", None),
    ("x", 4, "Float64", "output", "continuous", None),
    ("n", 5, "Int32", "input", "discrete", "0"),
    ("count", 6, "Int32", "output", "discrete", None),
    ("flag", 7, "Boolean", "input", "discrete", "false"),
    ("flag_out", 8, "Boolean", "output", "discrete", None),
    ("fail_at", 9, "Float64", "parameter", "fixed", "-1"),
    ("terminate_at", 10, "Float64", "parameter", "fixed", "-1"),
    ("event_at", 11, "Float64", "parameter", "fixed", "-1"),
    ("early_at", 12, "Float64", "parameter", "fixed", "-1"),
    ("bias", 13, "Float64", "parameter", "fixed", "0"),
]
OUTPUT_DEPENDENCIES = {3: "1", 4: "", 6: "5", 8: "7"}
FMI2_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
TOKEN = "{5f3c1a0e-9d2b-4c6e-8f10-probe0000001}"


def _compile(binary: Path, fmi2: bool, defines: tuple[str, ...] = ()) -> None:
    from fmus.toolkit.native_build import find_compiler, fmpy_include_dir

    binary.parent.mkdir(parents=True, exist_ok=True)
    command = [*find_compiler(None), "-shared", "-fPIC", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
               "-ffp-contract=off", f"-I{fmpy_include_dir()}", *(["-DPROBE_FMI2"] if fmi2 else []), *defines,
               "-o", str(binary), str(SOURCE), "-lm"]
    completed = subprocess.run(command, capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr


def fmi3_description(identifier: str, *, cosimulation: bool = True, clocks: bool = False,
                     scheduled: bool = False, model_exchange: bool = False, state: bool = True) -> str:
    """The FMI 3.0 modelDescription.xml of the probe (or of a variant to be refused)."""
    interfaces = []
    if model_exchange:
        interfaces.append(f'  <ModelExchange modelIdentifier="{identifier}"/>')
    if cosimulation:
        flags = ' canGetAndSetFMUState="true" canSerializeFMUState="true"' if state else ""
        event = ' hasEventMode="true"' if clocks else ""
        interfaces.append(f'  <CoSimulation modelIdentifier="{identifier}"{flags}{event}'
                          ' canHandleVariableCommunicationStepSize="true"/>')
    if scheduled:
        interfaces.append(f'  <ScheduledExecution modelIdentifier="{identifier}"/>')
    lines = []
    for name, vr, kind, causality, variability, start in VARIABLES:
        attributes = f'name="{name}" valueReference="{vr}" causality="{causality}" variability="{variability}"'
        if start is not None:
            attributes += f' start="{start}"'
        if clocks and causality == "input" and kind != "Boolean":
            attributes += ' clocks="14"'
        lines.append(f"    <{kind} {attributes}/>")
    if clocks:
        lines.append('    <Clock name="tick" valueReference="14" causality="input" variability="discrete"'
                     ' intervalVariability="triggered"/>')
    outputs = "\n".join(
        f'    <Output valueReference="{vr}"' + (f' dependencies="{d}"' if d else ' dependencies=""') + "/>"
        for vr, d in OUTPUT_DEPENDENCIES.items())
    unknowns = "\n".join(f'    <InitialUnknown valueReference="{vr}"/>' for vr in OUTPUT_DEPENDENCIES)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{identifier}" instantiationToken="{TOKEN}"
  description="tora-cosim test probe" generationTool="tora-cosim tests">
{chr(10).join(interfaces)}
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
{chr(10).join(lines)}
  </ModelVariables>
  <ModelStructure>
{outputs}
{unknowns}
  </ModelStructure>
</fmiModelDescription>
"""


def fmi2_description(identifier: str, dependencies: bool = True) -> str:
    """The FMI 2.0 modelDescription.xml of the probe's FMI 2.0 build: its outputs'
    dependencies as the FMI 3.0 one declares them (y on u, count on n, flag_out on
    flag: the C code computes them when an input is set), or, with ``dependencies``
    False, no dependencies attribute (the master then leaves the feedthrough alone)."""
    lines, index = [], {}
    for position, (name, vr, kind, causality, variability, start) in enumerate(VARIABLES, start=1):
        index[vr] = position
        start_attribute = f' start="{start}"' if start is not None else ""
        lines.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}"'
                     f' variability="{variability}"><{FMI2_TYPES[kind]}{start_attribute}/></ScalarVariable>')
    def declared(d: str) -> str:
        listed = " ".join(str(index[int(vr)]) for vr in d.split())
        return f' dependencies="{listed}"' if dependencies else ""

    outputs = "\n".join(f'      <Unknown index="{index[vr]}"{declared(d)}/>' for vr, d in OUTPUT_DEPENDENCIES.items())
    unknowns = "\n".join(f'      <Unknown index="{index[vr]}"/>' for vr in OUTPUT_DEPENDENCIES)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{identifier}" guid="{TOKEN}"
  description="tora-cosim test probe" generationTool="tora-cosim tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="{identifier}" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
    canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
{chr(10).join(lines)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _zip(fmu: Path, description: str, binary: Path | None, member: str | None) -> Path:
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", description)
        if binary is not None:
            archive.write(binary, member)
    return fmu


def build_probes(folder: Path) -> dict[str, Path]:
    """Every probe FMU in ``folder``: name -> path.

    Probe3 (FMI 3.0), Probe2 (FMI 2.0, the same C code), Probe2Undeclared (Probe2 without
    the outputs' dependencies), Probe3NoState (no FMU state),
    Probe3CsOnly (a binary without the functions of the other interfaces),
    and the ones to refuse: Probe3Clocked, Probe3Scheduled, Probe3ModelExchange."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    folder = Path(folder)
    binary3 = folder / "bin3" / f"probe3{sharedLibraryExtension}"
    binary2 = folder / "bin2" / f"probe2{sharedLibraryExtension}"
    _compile(binary3, fmi2=False)
    _compile(binary2, fmi2=True)
    cs_only = folder / "bin3cs" / f"probe3cs{sharedLibraryExtension}"
    _compile(cs_only, fmi2=False, defines=("-DPROBE_CS_ONLY",))
    fmus = {}

    def fmi3(name: str, binary: Path = binary3, **variant) -> None:
        member = f"binaries/{platform_tuple}/{name}{sharedLibraryExtension}"
        fmus[name] = _zip(folder / f"{name}.fmu", fmi3_description(name, **variant), binary, member)

    fmi3("Probe3")
    fmi3("Probe3NoState", state=False)
    fmi3("Probe3CsOnly", binary=cs_only)  # exports no model exchange / Scheduled Execution functions
    fmi3("Probe3Clocked", clocks=True)
    fmi3("Probe3Scheduled", cosimulation=False, scheduled=True)
    fmi3("Probe3ModelExchange", cosimulation=False, model_exchange=True)
    member = f"binaries/{platform}/Probe2{sharedLibraryExtension}"
    fmus["Probe2"] = _zip(folder / "Probe2.fmu", fmi2_description("Probe2"), binary2, member)
    member = f"binaries/{platform}/Probe2Undeclared{sharedLibraryExtension}"
    fmus["Probe2Undeclared"] = _zip(folder / "Probe2Undeclared.fmu", fmi2_description("Probe2Undeclared", False),
                                    binary2, member)
    return fmus
