"""Every native FMU on every platform it ships for, run as a user of that platform runs it:
tests/data/platform_host.c cross-compiled, natively on Linux x86-64, under Wine for
Windows x86-64, under qemu-aarch64 for Linux aarch64 (tests/platforms.py).  One host
process per platform runs all its jobs: every reference set of both native FMUs (FMI
2.0 and 3.0), the all-native closed loop over 30 s (Gauss-Seidel and Jacobi), FMU state
(get, set, serialize, deserialize, rerun), refusals, and on Windows the closed loop as
one FMU (fmpy's container).  aarch64 must be bit-identical to x86-64 (both glibc's libm,
no FMA contraction); Windows within 1e-12 relative (its libm is not glibc's).

Without a platform's tools (Debian gcc-mingw-w64-x86-64 and wine64, gcc-aarch64-linux-gnu
and qemu-user) its tests skip with the reason; under CI=true they fail instead.
"""

from __future__ import annotations

import csv
import functools
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator import compilers
from tests import platforms
from tests.platforms import TUPLES

pytestmark = [pytest.mark.integration, pytest.mark.fmu_build]

MODELS = ("ToraPlantNative", "SsgfptControllerNative", "ToraSensorNative")
VERSIONS = ("2.0", "3.0")
STEP = 0.001
LOOP_STEPS = 30000  # 30 s
STATE_STEPS = (400, 300)
#: Windows: its libm is not glibc's.  Per column, the largest difference relative to the
#: column's largest magnitude (a pointwise ratio is meaningless where a signal crosses
#: zero: 2e-9 at q = 4e-7 rad for a difference of 1e-15 rad).
WINDOWS_RELATIVE = 1e-12
#: The controller's torque over 30 s of closed loop (the gains amplify what libm's last
#: bits do to q; measured 1.1e-12); the issue's bound is on q1..q3.
WINDOWS_TORQUE_RELATIVE = 1e-11
KIND = {"Real": "r", "Float64": "r", "Integer": "i", "Int32": "i", "Boolean": "b"}
SIGNALS = [f"{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]
FIXED = {"ToraPlantNative": "M", "SsgfptControllerNative": "Kc", "ToraSensorNative": "seed"}
STATE_CASES = {"ToraPlantNative": ({"Q1": "1.0"}, ["q1", "q2", "q3", "dq1", "ddq3"]),
               "SsgfptControllerNative": ({"Lambda": "5.0"}, ["Q1", "qN1", "qN2", "ddq_des"]),
               "ToraSensorNative": ({"sigma_ddq1": "0.5", "tau_q1": "0.01", "delay_dq2": "3", "q1": "0.2"},
                                    ["q1_measured", "dq2_measured", "ddq1_measured"])}


def fmu_path(built: Path, version: str, model: str) -> Path:
    return built / f"{model}.fmu" if version == "2.0" else built / "fmi3" / f"{model}.fmu"


@functools.lru_cache(maxsize=None)
def variables(fmu: Path) -> dict:
    return {v.name: v for v in read_model_description(str(fmu), validate=False).modelVariables}


def typed(fmu: Path, name: str, value: str | None = None) -> str:
    variable = variables(fmu)[name]
    text = f"{KIND[variable.type]} {variable.valueReference}"
    if value is None:
        return text
    value = {"true": "1", "false": "0"}.get(str(value).lower(), str(value))
    return f"{text} {value}"


def reference_folders(model: str) -> list[Path]:
    from fmus.build import FMU_FOLDER

    return sorted(p.parent for p in (FMU_FOLDER / model / "references").rglob(f"{model}_ref.csv"))


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """A CSV with a header (True/False read as 1/0)."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    values = [[{"True": 1.0, "False": 0.0}.get(cell, None) if cell in ("True", "False") else float(cell)
               for cell in row] for row in rows[1:]]
    return rows[0], np.array(values, dtype=float)


def read_output(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", ndmin=2)


class Outcome:
    """One platform's host run: the jobs' output files and printed lines."""

    def __init__(self, platform: str, folder: Path, lines: list[str]) -> None:
        self.platform, self.folder, self.lines = platform, folder, lines

    def output(self, name: str) -> np.ndarray:
        return read_output(self.folder / f"{name}.csv")

    def printed(self, prefix: str) -> list[str]:
        return [line for line in self.lines if line.startswith(prefix)]


def platform_jobs(runner: platforms.Runner, built: Path, folder: Path) -> tuple[list[str], list[str]]:
    """Every job of one platform's run, and the name of each job's output file."""
    from orchestrator.tora.references import _model, start_values

    jobs, names = [], []
    for version in VERSIONS:
        specs = {}
        for model in MODELS:
            fmu = fmu_path(built, version, model)
            spec = specs[model] = platforms.fmu_spec(runner, fmu, folder / f"fmu-{version}-{model}")
            for reference in reference_folders(model):
                scenario, mode = reference.parent.name, reference.name
                name = f"refset-{version}-{model}-{scenario}-{mode}"
                inputs = reference / f"{model}_in.csv"
                in_columns = read_table(inputs)[0][1:] if inputs.exists() else []
                out_columns = read_table(reference / f"{model}_ref.csv")[0][1:]
                sets = start_values(_model(model), scenario, mode, fmu)
                steps = len(read_table(reference / f"{model}_ref.csv")[1]) - 1
                jobs.append(" ".join([
                    "refset", spec, repr(STEP), str(steps), runner.path(inputs) if inputs.exists() else "-",
                    runner.path(folder / f"{name}.csv"),
                    str(len(sets)), *(typed(fmu, n, v) for n, v in sets.items()),
                    str(len(in_columns)), *(typed(fmu, n) for n in in_columns),
                    str(len(out_columns)), *(typed(fmu, n) for n in out_columns),
                ]))
                names.append(name)
            sets, outputs = STATE_CASES[model]
            jobs.append(" ".join(["state", spec, repr(STEP), *map(str, STATE_STEPS), str(len(sets)),
                                  *(typed(fmu, n, v) for n, v in sets.items()), str(len(outputs)),
                                  *(str(variables(fmu)[n].valueReference) for n in outputs)]))
            jobs.append(f"refuse {spec} {STEP!r} {variables(fmu)[FIXED[model]].valueReference}")
        controller, plant = (fmu_path(built, version, m) for m in ("SsgfptControllerNative", "ToraPlantNative"))
        connections = [(1, variables(plant)[s].valueReference, 0, variables(controller)[s].valueReference)
                       for s in SIGNALS]
        connections.append((0, variables(controller)["Q1"].valueReference, 1, variables(plant)["Q1"].valueReference))
        records = [(1, variables(plant)[f"q{i}"].valueReference) for i in (1, 2, 3)]
        records.append((0, variables(controller)["Q1"].valueReference))
        for algorithm in ("gs", "jacobi"):
            name = f"loop-{version}-{algorithm}"
            sets = [f"0 {typed(controller, 'response_delay', '1')}"] if algorithm == "jacobi" else []
            jobs.append(" ".join([
                "loop", algorithm, repr(STEP), str(LOOP_STEPS), runner.path(folder / f"{name}.csv"),
                specs["SsgfptControllerNative"], specs["ToraPlantNative"],
                str(len(connections)), *(" ".join(map(str, c)) for c in connections),
                str(len(sets)), *sets, str(len(records)), *(f"{who} {vr}" for who, vr in records),
            ]))
            names.append(name)
        if runner.platform in ("x86_64-linux", "x86_64-windows"):  # fmpy ships a container for these
            loop = fmu_path(built, version, "ToraClosedLoopNative")
            outputs = ["plant.q1", "plant.q2", "plant.q3", "controller.Q1"]
            name = f"container-{version}"
            spec = platforms.fmu_spec(runner, loop, folder / f"fmu-{version}-container")
            jobs.append(" ".join(["refset", spec, repr(STEP), str(LOOP_STEPS), "-", runner.path(folder / f"{name}.csv"),
                                  "0", "0", str(len(outputs)), *(typed(loop, n) for n in outputs)]))
            names.append(name)
    return jobs, names


@pytest.fixture(scope="module")
def outcomes(built, tmp_path_factory):
    """platform -> Outcome, each platform's host run made once, on first use."""
    made: dict[str, Outcome] = {}

    def outcome(platform: str) -> Outcome:
        platforms.require(platform)
        if platform not in made:
            folder = tmp_path_factory.mktemp(f"platform-{platform}")
            runner = platforms.build_runner(platform, folder / "host")
            jobs, _ = platform_jobs(runner, built, folder)
            made[platform] = Outcome(platform, folder, runner.run(jobs))
        return made[platform]

    return outcome


def agree(platform: str, mine: np.ndarray, expected: np.ndarray, what: str, bounds=None) -> None:
    """aarch64 and x86-64 Linux: bit for bit; Windows: each column within 1e-12 of its
    largest magnitude (``bounds``: column -> another bound)."""
    assert mine.shape == expected.shape, (what, mine.shape, expected.shape)
    if platform == "x86_64-windows":
        mine, expected = np.atleast_2d(mine), np.atleast_2d(expected)
        scale = np.maximum(np.max(np.abs(expected), axis=0), np.finfo(float).tiny)
        worst = np.max(np.abs(mine - expected), axis=0) / scale
        allowed = np.array([(bounds or {}).get(column, WINDOWS_RELATIVE) for column in range(worst.size)])
        assert np.all(worst <= allowed), (what, worst)
    else:
        assert np.array_equal(mine, expected), (what, np.max(np.abs(mine - expected)))


@pytest.mark.parametrize("platform", TUPLES)
def test_every_reference_set_is_reproduced_on_each_platform(outcomes, platform):
    outcome = outcomes(platform)
    checked = 0
    for version in VERSIONS:
        for model in MODELS:
            for reference in reference_folders(model):
                name = f"refset-{version}-{model}-{reference.parent.name}-{reference.name}"
                expected = read_table(reference / f"{model}_ref.csv")[1]
                agree(platform, outcome.output(name), expected, name)
                checked += 1
    assert checked == 2 * sum(len(reference_folders(m)) for m in MODELS) >= 16


@pytest.mark.parametrize("platform", [p for p in TUPLES if p != "x86_64-linux"])
def test_the_all_native_closed_loop_over_30_s_agrees_with_linux_x86_64(outcomes, platform):
    outcome, linux = outcomes(platform), outcomes("x86_64-linux")
    for version in VERSIONS:
        for algorithm in ("gs", "jacobi"):
            name = f"loop-{version}-{algorithm}"
            mine, reference = outcome.output(name), linux.output(name)
            assert len(reference) == LOOP_STEPS + 1 and np.max(np.abs(reference[:, 4])) > 1.0  # a run that moves
            agree(platform, mine, reference, name, {4: WINDOWS_TORQUE_RELATIVE})


def test_the_host_loop_is_the_masters_loop(outcomes, built):
    """The C host's Gauss-Seidel and Jacobi loops on Linux x86-64 are our master's, bit
    for bit: what the other platforms are compared with is the project's closed loop."""
    from orchestrator.tora import api

    linux = outcomes("x86_64-linux")
    for algorithm, options in (("gs", {"algorithm": "gauss-seidel"}),
                               ("jacobi", {"algorithm": "jacobi", "parameter_set": "jacobi"})):
        frame = api.simulate(built / "ToraClosedLoopNative.ssp", stop_time=5.0, **options)
        columns = ["plant.q1", "plant.q2", "plant.q3", "controller.Q1"]
        master = frame[columns].to_numpy(np.float64)
        host = linux.output(f"loop-2.0-{algorithm}")[: len(master), 1:]
        assert np.array_equal(host, master), (algorithm, np.max(np.abs(host - master)))


@pytest.mark.parametrize("platform", TUPLES)
def test_fmu_state_is_got_set_serialized_and_restored_on_each_platform(outcomes, platform):
    outcome, linux = outcomes(platform), outcomes("x86_64-linux")
    lines = outcome.printed("state ")
    assert len(lines) == 5 * len(VERSIONS) * len(MODELS)
    for index in range(0, len(lines), 5):
        saved, size, a, b, c = lines[index:index + 5]
        assert size.startswith("state bytes ") and int(size.split()[2]) > 0
        assert a.split()[2:] == b.split()[2:] == c.split()[2:], (platform, a, b, c)  # restored and rerun exactly
        assert a.split()[2:] != saved.split()[2:]  # the rerun moves on
    mine = [line for line in lines if not line.startswith("state bytes")]
    reference = [line for line in linux.printed("state ") if not line.startswith("state bytes")]
    assert len(mine) == len(reference)
    for line, expected in zip(mine, reference):
        agree(platform, np.array(line.split()[2:], dtype=float), np.array(expected.split()[2:], dtype=float), line)


@pytest.mark.parametrize("platform", TUPLES)
def test_refusals_are_errors_with_one_log_line_on_each_platform(outcomes, platform):
    outcome, linux = outcomes(platform), outcomes("x86_64-linux")
    refusals = outcome.printed("refuse ")
    assert len(refusals) == 5 * len(VERSIONS) * len(MODELS)
    for line in refusals:
        _, call, status, logs = line.split()
        expected_status = "-1" if call == "instantiate-wrong-token" else "3"  # NULL; fmi2Error / fmi3Error
        assert (status, logs) == (expected_status, "1"), line
    assert refusals == linux.printed("refuse ")
    assert outcome.printed("log ") == linux.printed("log ")  # the same messages, word for word


def test_the_windows_closed_loop_runs_as_one_fmu_through_the_container(outcomes, built):
    """ToraClosedLoopNative.fmu (FMI 2.0 and 3.0) carries fmpy's Windows container DLL
    beside the nested FMUs' Windows DLLs: the same 30 s as on Linux x86-64."""
    outcome, linux = outcomes("x86_64-windows"), outcomes("x86_64-linux")
    for version in VERSIONS:
        mine, reference = outcome.output(f"container-{version}"), linux.output(f"container-{version}")
        assert len(reference) == LOOP_STEPS + 1 and np.max(np.abs(reference[:, 4])) > 1.0
        agree("x86_64-windows", mine, reference, f"container-{version}", {4: WINDOWS_TORQUE_RELATIVE})
        # the container's Jacobi loop is the native FMUs' own Jacobi loop
        assert np.array_equal(reference, linux.output(f"loop-{version}-jacobi"))


# -- what the FMUs carry ------------------------------------------------------------------------


def pe_imports(data: bytes) -> tuple[int, list[str]]:
    """(machine, names of the DLLs imported) of a PE file, read from its headers."""
    import struct

    pe = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[pe:pe + 4] == b"PE\0\0", "not a PE file"
    machine, sections, _, _, _, optional_size, _ = struct.unpack_from("<HHIIIHH", data, pe + 4)
    optional = pe + 24
    assert struct.unpack_from("<H", data, optional)[0] == 0x20B, "not PE32+"
    import_rva = struct.unpack_from("<I", data, optional + 112 + 8)[0]  # data directory 1
    table = [struct.unpack_from("<8sIIII", data, optional + optional_size + 40 * i) for i in range(sections)]

    def offset(rva: int) -> int:
        for _, size, address, raw_size, raw in table:
            if address <= rva < address + max(size, raw_size):
                return raw + rva - address
        raise AssertionError(f"RVA {rva:#x} in no section")

    names, cursor = [], offset(import_rva)
    while True:
        descriptor = struct.unpack_from("<IIIII", data, cursor)
        if not any(descriptor):
            return machine, names
        start = offset(descriptor[3])
        names.append(data[start:data.index(b"\0", start)].decode())
        cursor += 20


#: What every Windows installation has: the kernel and the C runtime that mingw-w64 links.
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll"}


def native_fmus(built: Path) -> list[Path]:
    return [fmu_path(built, version, model) for version in VERSIONS for model in MODELS]


def test_windows_dlls_import_nothing_but_system_dlls(built):
    platforms.require("x86_64-windows")
    import zipfile

    for fmu in native_fmus(built):
        folder = compilers.PLATFORMS["x86_64-windows"].folder(read_model_description(str(fmu)).fmiVersion)
        with zipfile.ZipFile(fmu) as archive:
            dlls = [name for name in archive.namelist() if name.startswith(f"binaries/{folder}/")]
            assert len(dlls) == 1 and dlls[0].endswith(".dll"), dlls
            machine, imports = pe_imports(archive.read(dlls[0]))
        assert machine == 0x8664  # x86-64
        assert imports and {name.lower() for name in imports} <= SYSTEM_DLLS, (fmu, imports)  # no libgcc_s DLL


def test_pe_imports_sees_a_dll_that_is_not_a_system_one(tmp_path):
    """The import check would see a libgcc DLL: a DLL linked without -static-libgcc
    that needs libgcc's 128-bit division imports libgcc_s_seh-1.dll."""
    platforms.require("x86_64-windows")
    import subprocess

    source = tmp_path / "division.c"
    source.write_text("__int128 divide(__int128 a, __int128 b) { return a / b; }\n")
    compiler = compilers.find_compiler(compilers.PLATFORMS["x86_64-windows"])
    shared = tmp_path / "shared.dll"
    subprocess.run([*compiler, "-shared", "-shared-libgcc", "-o", str(shared), str(source)], check=True)
    assert "libgcc_s_seh-1.dll" in pe_imports(shared.read_bytes())[1]
    static = tmp_path / "static.dll"
    subprocess.run([*compiler, "-shared", "-static-libgcc", "-o", str(static), str(source)], check=True)
    assert {name.lower() for name in pe_imports(static.read_bytes())[1]} <= SYSTEM_DLLS


@pytest.mark.parametrize("platform", TUPLES)
def test_every_native_fmu_carries_a_binary_for_the_platform(built, platform):
    platforms.require(platform)
    import zipfile

    from orchestrator.binaries import MACHINES

    target = compilers.PLATFORMS[platform]
    for fmu in native_fmus(built):
        description = read_model_description(str(fmu))
        name = f"binaries/{target.folder(description.fmiVersion)}/{description.coSimulation.modelIdentifier}{target.extension}"
        with zipfile.ZipFile(fmu) as archive:
            data = archive.read(name)
        if target.extension == ".so":
            assert data[:4] == b"\x7fELF"
            machine = MACHINES[int.from_bytes(data[18:20], "little")]
            assert machine == {"x86_64-linux": "x86-64", "aarch64-linux": "AArch64"}[platform]


def test_the_build_says_which_platforms_each_fmu_got(built):
    """tora-cosim build's platform line per FMU (the build of the session had every
    cross compiler, so no native FMU skipped a platform)."""
    for platform in TUPLES:
        platforms.require(platform)
    from orchestrator.tora.system import platform_lines

    products = sorted(built.glob("*.fmu")) + sorted((built / "fmi3").glob("*.fmu"))
    lines = {line.split(": ", 1)[0]: line.split(": ", 1)[1] for line in platform_lines(products, {})}
    assert lines[str(built / "ToraPlantNative.fmu")] == "platforms aarch64-linux, linux64, win64; skipped none"
    assert lines[str(built / "fmi3" / "SsgfptControllerNative.fmu")] == (
        "platforms aarch64-linux, x86_64-linux, x86_64-windows; skipped none")
    assert lines[str(built / "ToraPlant.fmu")].startswith("platforms linux64 (pythonfmu FMU: it needs a CPython")
    assert lines[str(built / "ToraClosedLoopNative.fmu")].startswith("platforms linux64, win64 (fmpy's container")
    assert lines[str(built / "ToraClosedLoop.fmu")].startswith("platforms linux64 (fmpy's container")
    skipped = platform_lines([built / "ToraPlantNative.fmu"], {"aarch64-linux": "no aarch64-linux-gnu-gcc"})
    assert skipped == [f"{built / 'ToraPlantNative.fmu'}: platforms aarch64-linux, linux64, win64; "
                       "skipped aarch64-linux: no aarch64-linux-gnu-gcc"]
