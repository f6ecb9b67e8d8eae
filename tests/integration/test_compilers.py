"""orchestrator/compilers.py, the one compiler helper, and ``tora-cosim build
--platforms``: which platforms a build gets, which it skips and why, and a required
platform without its compiler as one line."""

from __future__ import annotations

import pytest

from orchestrator import compilers
from orchestrator.tora.cli import main

WINDOWS = compilers.PLATFORMS["x86_64-windows"]
ARM = compilers.PLATFORMS["aarch64-linux"]


def test_every_platform_compiles_without_fma_contraction_and_windows_links_libgcc_statically():
    for platform in compilers.PLATFORMS.values():
        command = compilers.shared_library_command(platform, ["cc"], ["a.c"], "a" + platform.extension)
        assert "-ffp-contract=off" in command and "-shared" in command
    assert "-static-libgcc" in compilers.shared_library_command(WINDOWS, ["cc"], ["a.c"], "a.dll")
    assert [p.folder("2.0") for p in compilers.PLATFORMS.values()] == ["linux64", "win64", "aarch64-linux"]
    assert [p.folder("3.0") for p in compilers.PLATFORMS.values()] == ["x86_64-linux", "x86_64-windows", "aarch64-linux"]


def test_a_missing_cross_compiler_is_skipped_with_the_reason(monkeypatch):
    monkeypatch.setenv(WINDOWS.variable, "no-such-mingw-gcc")
    choice = compilers.select_platforms()
    assert WINDOWS not in choice.targets and compilers.HOST_PLATFORM in choice.targets
    assert "gcc-mingw-w64-x86-64" in choice.skipped["x86_64-windows"]


def test_a_required_platform_without_its_compiler_is_one_error(monkeypatch):
    monkeypatch.setenv(ARM.variable, "no-such-aarch64-gcc")
    with pytest.raises(compilers.CompilerNotFound) as raised:
        compilers.select_platforms(["linux64", "aarch64-linux"])
    message = str(raised.value)
    assert "\n" not in message and "no-such-aarch64-gcc" in message and "gcc-aarch64-linux-gnu" in message
    with pytest.raises(compilers.CompilerError, match="unknown platform 'riscv64-linux'"):
        compilers.select_platforms(["riscv64-linux"])


def test_required_platforms_are_exactly_those_asked_for():
    choice = compilers.select_platforms(["x86_64-linux"])
    assert choice.targets == (compilers.HOST_PLATFORM,)
    assert set(choice.skipped) == {"x86_64-windows", "aarch64-linux"}


def test_build_platforms_fails_in_one_line_before_building(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv(WINDOWS.variable, "no-such-mingw-gcc")
    out = tmp_path / "b"
    assert main(["build", "--out", str(out), "--platforms", "x86_64-linux,x86_64-windows"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith("tora-cosim: error: no C compiler for x86_64-windows")
    assert "gcc-mingw-w64-x86-64" in error[0] and not out.exists()


def test_a_compile_error_is_summarised_in_one_line(tmp_path):
    source = tmp_path / "broken.c"
    source.write_text("int f(void) { return undeclared; }\n")
    with pytest.raises(compilers.CompileFailed) as raised:
        compilers.compile_shared(compilers.HOST_PLATFORM, [source], tmp_path / "broken.so")
    assert "\n" not in str(raised.value) and "undeclared" in str(raised.value)


def test_platform_tests_skip_without_their_tools_but_fail_under_ci(monkeypatch, tmp_path):
    from tests import platforms

    monkeypatch.setenv("PATH", str(tmp_path))  # no compiler, no wine, no qemu
    assert platforms.missing_tools("aarch64-linux") == "no aarch64-linux-gnu-gcc (Debian gcc-aarch64-linux-gnu)"
    assert platforms.missing_tools("x86_64-windows") == "no x86_64-w64-mingw32-gcc (Debian gcc-mingw-w64-x86-64)"
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="x86_64-windows tests need no x86_64-w64-mingw32-gcc"):
        platforms.require("x86_64-windows")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true: aarch64-linux tests need"):
        platforms.require("aarch64-linux")
