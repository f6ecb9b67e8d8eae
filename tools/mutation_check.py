#!/usr/bin/env python3
"""Plant a fixed list of plausible bugs, one at a time, and check the tests catch each.

Each mutant is one text substitution in one file of a temporary copy of the
repository (the working tree is never touched).  The copy first runs the chosen
tests unmutated (they must pass), then once per mutant; a mutant whose run passes
*survived*: the test suite cannot tell that bug from correct code.  The script
exits 1 if any mutant survives, 2 if a pattern is no longer found exactly once
(the code drifted: update the list) or the unmutated run fails.

    python tools/mutation_check.py                 # all mutants, the default tests
    python tools/mutation_check.py --list          # the mutants
    python tools/mutation_check.py --only eq2-sign --only rk-coefficient
    python tools/mutation_check.py --tests tests/unit/test_control_law.py

Not part of the default test run: it takes a few minutes (each mutant is a pytest
run, stopped at its first failure).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The tests each mutant runs against, fast ones first (pytest stops at the first failure).
DEFAULT_TESTS = (
    "tests/unit/test_control_law.py",
    "tests/unit/test_ssgfpt.py",
    "tests/unit/test_schedule.py",
    "tests/unit/test_tracking_and_models.py",
    "tests/unit/test_plant_physics.py",
    "tests/integration/test_csv_output.py",
    "tests/integration/test_closed_loop.py",
    "tests/integration/test_stepper.py",
    "tests/unit/test_step_control.py",
    "tests/unit/test_check_boundary.py",
    "tests/unit/test_claims_verdicts.py",
)


def leading(test: str) -> tuple[str, ...]:
    """DEFAULT_TESTS with the one that targets a mutant first (-x stops there if it fails)."""
    return (test, *(t for t in DEFAULT_TESTS if t != test))


STEP_CONTROL_TESTS = leading("tests/unit/test_step_control.py")
#: The C plant against the Python one at coarse steps (builds the FMUs: ~20 s a run).
NATIVE_TESTS = ("tests/fmu/test_native_bit_identity.py",)
#: The journal's unit tests (its sweeps on built FMUs: tests/integration/test_sweep_resume_runs.py).
JOURNAL_TESTS = ("tests/unit/test_sweep_resume.py",)


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str
    old: str
    new: str
    why: str
    tests: tuple[str, ...] = ()  # the tests for this mutant instead of DEFAULT_TESTS (fast ones that reach it)


MUTANTS = (
    Mutant("sigmoid-stretch", "controller/ssgfpt.py",
           "self._s = 1.0 + self._half", "self._s = 1.0 + 0.9 * self._half",
           "h's stretch s = 1 + (Kc + Jc)/2 of eq. (3b) off by a constant"),
    Mutant("eq2-sign", "controller/ssgfpt.py",
           "return self.F(Ac * (response - desired) + x_star)", "return self.F(Ac * (desired - response) + x_star)",
           "the sign of the response error in eq. (2)"),
    Mutant("pd-damping", "controller/tracking.py",
           "2.0 * Lambda * derror", "Lambda * derror",
           "eq. (8c) with Λ instead of 2Λ on the error rate"),
    Mutant("tau-na-off-by-one", "controller/schedule.py",
           "return time_in_slot >= self.tau_na - SLOT_TOLERANCE", "return time_in_slot > self.tau_na + SLOT_TOLERANCE",
           "adaptivity one cycle late after each slot start"),
    Mutant("slot-boundary", "controller/schedule.py",
           "if phase < starts[1] - SLOT_TOLERANCE:", "if phase <= starts[1] + SLOT_TOLERANCE:",
           "the cycle on the q1/q2 boundary still counted as q1"),
    Mutant("response-delay-pairing", "controller/law.py",
           "response, ddq_des, history[-stride])", "response, ddq_des, history[-1])",
           "the response paired with the newest input, whatever response_delay says"),
    Mutant("eq6-sign", "controller/inverse_models.py",
           "return -inertia * acceleration + coupling - gravity", "return inertia * acceleration + coupling - gravity",
           "eq. (6) without the minus of q2'' = -q1''"),
    Mutant("plant-mass-matrix", "fmus/ToraPlant/toraplant_physics.py",
           "self._mL = self.m * self.L", "self._mL = self.m * self.L * self.L",
           "m·L of eq. (4) as m·L² everywhere (the same at the default L = 1)"),
    Mutant("rk-coefficient", "fmus/ToraPlant/toraplant_physics.py",
           "h * (32 / 9)", "h * (32 / 8)",
           "a Dormand–Prince stage coefficient (a43) mistyped", STEP_CONTROL_TESTS),
    Mutant("gauss-seidel-order", "orchestrator/master.py",
           "for gather, inputs, write, do_step, read in plan:",
           "for gather, inputs, write, do_step, read in reversed(plan):",
           "the Python loop steps the plant before the controller"),
    Mutant("jacobi-value-move", "orchestrator/master.py",
           "                    for gather, inputs, write, _, _ in plan:\n"
           "                        if gather is not None:\n"
           "                            take(gather, out=inputs)\n"
           "                        if write is not None:\n"
           "                            write()\n"
           "                    for _, _, _, do_step, _ in plan:\n"
           "                        try:\n"
           "                            do_step(t, h)\n"
           "                        except SimulationTerminated as request:\n"
           "                            ending = ending or request\n"
           "                    for _, _, _, _, read in plan:\n"
           "                        read()\n",
           "                    for gather, inputs, write, do_step, read in plan:\n"
           "                        if gather is not None:\n"
           "                            take(gather, out=inputs)\n"
           "                        if write is not None:\n"
           "                            write()\n"
           "                        try:\n"
           "                            do_step(t, h)\n"
           "                        except SimulationTerminated as request:\n"
           "                            ending = ending or request\n"
           "                        read()\n",
           "Jacobi's values move right after each slave's step (the plant sees cycle k's torque)"),
    Mutant("feedthrough-pass-dropped", "orchestrator/master.py",
           "for gather, inputs, write, _, read in feedthrough:",
           "for gather, inputs, write, _, read in feedthrough[:0]:",
           "the Python loop's Jacobi step without the feedthrough pass (a sensor adds a step of delay)",
           leading("tests/integration/test_feedthrough.py")),
    Mutant("c-kernel-order", "orchestrator/_stepper.c",
           "        for (int s = 0; s < n; s++)\n            if (!set_inputs(sys, s, failure) || !do_step",
           "        for (int s = n - 1; s >= 0; s--)\n            if (!set_inputs(sys, s, failure) || !do_step",
           "the C kernel's Gauss–Seidel order reversed"),
    Mutant("csv-drops-last-row", "orchestrator/csvfile.py",
           "        try:\n            self._write(final=True)\n",
           "        try:\n            del self._pending[-1:]\n            self._write(final=True)\n",
           "the CSV writer loses the last pending row at the end"),
    Mutant("csv-not-round-trip", "orchestrator/csvfile.py",
           'fields = ["%r"] + ["%r" if kind == "Real"', 'fields = ["%r"] + ["%.15g" if kind == "Real"',
           "Reals written with 15 digits instead of repr (not round-trip exact)"),
    # -- paths the default 1 ms loop never takes (issue 25) --
    Mutant("error-norm-divisor", "fmus/ToraPlant/toraplant_physics.py",
           "math.sqrt(total / 6.0)", "math.sqrt(total / 5.0)",
           "the RMS error norm over five components instead of six", STEP_CONTROL_TESTS),
    Mutant("error-norm-index", "fmus/ToraPlant/toraplant_physics.py",
           "(atol + rtol * max(abs(q2), abs(n2)))", "(atol + rtol * max(abs(q1), abs(n1)))",
           "q2's error weighted by q1's size (a wrong state index in the norm)", STEP_CONTROL_TESTS),
    Mutant("step-exponent", "fmus/ToraPlant/toraplant_physics.py",
           "factor = min(self.MAX_FACTOR, self.SAFETY * error_norm ** -0.2)",
           "factor = min(self.MAX_FACTOR, self.SAFETY * error_norm ** -0.25)",
           "an accepted step grows by norm^(-1/4), not the 5th-order pair's norm^(-1/5)", STEP_CONTROL_TESTS),
    Mutant("growth-after-rejection", "fmus/ToraPlant/toraplant_physics.py",
           "factor = min(1.0, factor)", "factor = max(1.0, factor)",
           "the step right after a rejection may grow (and never shrinks)", STEP_CONTROL_TESTS),
    Mutant("landing-proposal", "fmus/ToraPlant/toraplant_physics.py",
           "elif self.step_size is None or h * factor > self.step_size:", "elif self.step_size is None:",
           "a landing step's larger proposal is dropped", STEP_CONTROL_TESTS),
    Mutant("error-norm-index-native", "fmus/toolkit/native/dp45.c",
           "py_max(fabs(y[i]), fabs(y_new[i]))", "py_max(fabs(y[0]), fabs(y_new[0]))",
           "the C integrator weighting every state's error by the first state's size", NATIVE_TESTS),
    Mutant("slot-wrap", "controller/schedule.py",
           "turns = math.floor((t + SLOT_TOLERANCE) / period)", "turns = math.floor(t / period)",
           "the period's wrap without the boundary tolerance (k h an ulp short of it stays in slot 3)"),
    Mutant("slot-wrap-modulo", "controller/schedule.py",
           "phase = t - turns * period", "phase = t % period",
           "the phase by a modulo that disagrees with the tolerant turn count"),
    Mutant("check-boundary", "orchestrator/check.py",
           "return self.max_error <= self.tolerance and", "return self.max_error < self.tolerance and",
           "an error of exactly the tolerance fails check", leading("tests/unit/test_check_boundary.py")),
    Mutant("check-rtol-scale", "orchestrator/check.py",
           "tolerance = atol + rtol * float(np.max(np.abs(reference[name])))",
           "tolerance = atol + rtol * float(np.max(reference[name]))",
           "rtol scaled by max(reference), not max|reference|", leading("tests/unit/test_check_boundary.py")),
    Mutant("claim-vicinity-inverted", "orchestrator/tora/claims.py",
           '"holds": all(ad < na for na, ad in whole.values()),', '"holds": all(ad > na for na, ad in whole.values()),',
           "the vicinity claim holds when adaptivity makes the RMS worse", leading("tests/unit/test_claims_verdicts.py")),
    Mutant("claim-tenfold-boundary", "orchestrator/tora/claims.py",
           '"holds": all(ratio >= TEN for ratio in ratios.values()),',
           '"holds": all(ratio > TEN for ratio in ratios.values()),',
           "exactly tenfold smaller slot-end errors no longer count as tenfold", leading("tests/unit/test_claims_verdicts.py")),
    Mutant("journal-first-row-wins", "orchestrator/tora/sweep/journal.py",
           'elif row.get("status") == "ok" or rows.get(row["key"], {}).get("status") != "ok":',
           'elif row["key"] not in rows:',
           "the journal's first row of a run wins: failed-then-ok is redone", JOURNAL_TESTS),
    Mutant("journal-last-row-wins", "orchestrator/tora/sweep/journal.py",
           'elif row.get("status") == "ok" or rows.get(row["key"], {}).get("status") != "ok":',
           "else:",
           "the journal's last row of a run wins: ok-then-failed is redone", JOURNAL_TESTS),
)


class Drift(Exception):
    """A mutant's pattern is not in its file exactly once."""


def copy_repository(target: Path) -> None:
    """The tracked and untracked-but-not-ignored files of the working tree."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():
            destination = target / name
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, destination)


def check_patterns(copy: Path, mutants) -> None:
    for mutant in mutants:
        count = (copy / mutant.path).read_text().count(mutant.old)
        if count != 1:
            raise Drift(f"{mutant.name}: the pattern is found {count} times in {mutant.path}, not once:\n{mutant.old}")


def run_tests(copy: Path, tests, environment) -> tuple[bool, str]:
    """(passed, the first failure's line) of one pytest run in the copy."""
    completed = subprocess.run(
        [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly", *tests],
        cwd=copy, env=environment, capture_output=True, text=True,
    )
    lines = [line for line in completed.stdout.splitlines() if line.strip()]
    failed = [line for line in lines if line.startswith(("FAILED", "ERROR"))]
    return completed.returncode == 0, (failed[0] if failed else (lines[-1] if lines else completed.stderr[-300:]))


def environment_for(copy: Path, cache: Path) -> dict[str, str]:
    environment = {k: v for k, v in os.environ.items() if k != "ORCHESTRATOR_PURE_PYTHON"}
    environment.update(PYTHONPATH=str(copy), PYTHONDONTWRITEBYTECODE="1", XDG_CACHE_HOME=str(cache))
    return environment


def imports_from(copy: Path, environment) -> None:
    """The copy's modules, not the installed working tree's, must be the ones tested."""
    probe = "import controller, fmus, orchestrator; print(controller.__file__, fmus.__file__, orchestrator.__file__)"
    files = subprocess.run([sys.executable, "-c", probe], cwd=copy, env=environment, capture_output=True, text=True,
                           check=True).stdout.split()
    outside = [f for f in files if not Path(f).resolve().is_relative_to(copy.resolve())]
    if outside:
        raise SystemExit(f"mutation check: the copy imports {outside} from outside {copy}; nothing would be tested")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--only", action="append", metavar="NAME", help="run only this mutant (repeatable)")
    parser.add_argument("--tests", nargs="+", default=None,
                        help=f"pytest arguments for every mutant (default: {' '.join(DEFAULT_TESTS)}, "
                             "or the mutant's own tests)")
    args = parser.parse_args(argv)
    if args.list:
        for mutant in MUTANTS:
            print(f"{mutant.name:24} {mutant.path:40} {mutant.why}")
        return 0
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTANTS}
    if unknown:
        parser.error(f"no such mutant: {', '.join(sorted(unknown))}")

    with tempfile.TemporaryDirectory(prefix="tora-mutants-") as temporary:
        copy, cache = Path(temporary) / "repo", Path(temporary) / "cache"
        copy_repository(copy)
        try:
            check_patterns(copy, MUTANTS)
        except Drift as drift:
            print(f"mutation check: {drift}", file=sys.stderr)
            return 2
        environment = environment_for(copy, cache)
        imports_from(copy, environment)

        def tests_for(mutant: Mutant) -> list[str]:
            return list(args.tests) if args.tests is not None else list(mutant.tests or DEFAULT_TESTS)

        every = list(dict.fromkeys(test for mutant in chosen for test in tests_for(mutant)))
        began = time.monotonic()
        passed, detail = run_tests(copy, every, environment)
        if not passed:
            print(f"mutation check: the unmutated tests fail, nothing to compare: {detail}", file=sys.stderr)
            return 2
        print(f"unmutated: {detail.strip('= ')} ({time.monotonic() - began:.0f} s)")
        survivors = []
        for mutant in chosen:
            target = copy / mutant.path
            original = target.read_text()
            target.write_text(original.replace(mutant.old, mutant.new))
            began = time.monotonic()
            try:
                passed, detail = run_tests(copy, tests_for(mutant), environment)
            finally:
                target.write_text(original)
            verdict = "SURVIVED" if passed else "killed"
            print(f"{verdict:8} {mutant.name:24} {time.monotonic() - began:4.0f} s  {'' if passed else detail}")
            if passed:
                survivors.append(mutant)
        print(f"{len(chosen) - len(survivors)} of {len(chosen)} mutants killed")
        for mutant in survivors:
            print(f"survived: {mutant.name} ({mutant.path}): {mutant.why}")
        return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
