"""The two third-party Jacobi masters from PyPI, libcosimpy (libcosim) and ecospy (Ecos),
each driven as a user of it would (copied in docs/other-tools.md), in a child process of
its own: this module run as a script (python tests/vendor_masters.py libcosim|ecos SSP
STEPS OUT.npy [PARAMETER_SET]).  Ecos needs LD_LIBRARY_PATH set when the process
starts, and two libraries loading pythonfmu FMUs share one interpreter."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time as clock
from pathlib import Path

import numpy as np

COLUMNS = ["controller.Q1"] + [f"plant.{kind}{i}" for kind in ("q", "dq", "ddq") for i in (1, 2, 3)]


def _environment(master: str) -> dict[str, str]:
    env = dict(os.environ)
    if master == "ecos":
        # libecosc.so needs libtbb.so.12, which the tbb wheel puts in the environment's lib/.
        lib = str(Path(sys.prefix) / "lib")
        env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (lib, env.get("LD_LIBRARY_PATH")) if p)
    return env


class _Run:
    """A master running in a subprocess; ``result()`` waits for it."""

    def __init__(self, master: str, ssp: Path, steps: int, out: Path, parameter_set: str | None = None) -> None:
        self.master, self.out = master, out
        command = [sys.executable, __file__, master, str(ssp), str(steps), str(out), parameter_set or "-"]
        self.process = subprocess.Popen(
            command, env=_environment(master), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    def result(self, timeout: float = 300) -> tuple[np.ndarray, dict]:
        stdout, stderr = self.process.communicate(timeout=timeout)
        assert self.process.returncode == 0, f"{self.master} exited with {self.process.returncode}:\n{stderr[-3000:]}"
        report = json.loads(stdout.strip().splitlines()[-1])
        return np.load(self.out), report


# -- the two masters, as a user of each would drive them (copied in docs/other-tools.md) --
def run_libcosim(ssp: str, steps: int, columns: list[str]):
    """libcosimpy: (rows after steps 1..steps, controller.response_delay as applied)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    # Step from <osp:FixedStepAlgorithm>; each component's first parameter set applied.
    execution = CosimExecution.from_ssp_file(ssp)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}

    def variable(name):
        instance, var = name.split(".", 1)
        index = slaves[instance]
        return index, next(v.reference for v in execution.slave_variables(index) if v.name.decode() == var)

    series = CosimObserver.create_time_series(buffer_size=steps + 1)
    last = CosimObserver.create_last_value()
    execution.add_observer(series)
    execution.add_observer(last)
    refs = [variable(name) for name in columns]
    for index, reference in refs:
        series.start_time_series(index, reference, CosimVariableType.REAL)
    assert execution.step(steps)
    rows = np.empty((steps, len(columns)))
    for j, (index, reference) in enumerate(refs):
        # from_step=1: libcosimpy 0.0.6 trims one sample too many when step 0 is included.
        _, step_numbers, values = series.time_series_real_samples(index, reference, from_step=1, sample_count=steps)
        assert list(step_numbers) == list(range(1, steps + 1))
        rows[:, j] = values
    index, reference = variable("controller.response_delay")
    return rows, last.last_integer_values(index, [reference])[0]


def run_ecos(ssp: str, steps: int, columns: list[str], parameter_set: str | None = "jacobi"):
    """ecospy: (rows after steps 1..steps, controller.response_delay as applied)."""
    from ecospy import EcosSimulation

    identifiers = [name.replace(".", "::", 1) for name in columns]  # Ecos: instance::variable
    rows = np.empty((steps, len(columns)))
    with EcosSimulation(ssp_path=ssp, step_size=0.001) as sim:  # Ecos does not read the SSP's step
        assert sim.init(parameter_set=parameter_set)  # applies that one named set, nothing without
        delay = sim.get_integer("controller::response_delay")
        for k in range(steps):
            sim.step()
            rows[k] = [sim.get_real(identifier) for identifier in identifiers]
        sim.terminate()
    return rows, delay


def _main(argv: list[str]) -> None:
    """python tests/vendor_masters.py libcosim|ecos SSP STEPS OUT.npy [PARAMETER_SET]"""
    master, ssp, steps, out = argv[0], argv[1], int(argv[2]), argv[3]
    began = clock.perf_counter()
    if master == "libcosim":
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        log_output_level(CosimLogLevel.WARNING)
        rows, delay = run_libcosim(ssp, steps, COLUMNS)
    else:
        parameter_set = argv[4] if len(argv) > 4 and argv[4] != "-" else None
        rows, delay = run_ecos(ssp, steps, COLUMNS, parameter_set)
    np.save(out, rows)
    print(json.dumps({"response_delay": delay, "wall_time": clock.perf_counter() - began}), flush=True)


if __name__ == "__main__":
    _main(sys.argv[1:])
