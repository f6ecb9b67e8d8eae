"""The command line run in this process, and the shape of its bad-input answer."""

from __future__ import annotations


def cli(arguments: list[str], capsys) -> tuple[int, str]:
    """(exit code, stderr) of the command line run in this process."""
    from orchestrator.tora.cli import main

    try:
        code = main(arguments)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    return code, capsys.readouterr().err.strip()


def one_line_exit_2(code: int, err: str, *expected: str) -> None:
    """Exit 2, one line, no traceback, and every expected text in it."""
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for text in expected:
        assert text in err, err


def cli_streams(arguments: list[str], capsys) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the command line run in this process."""
    from orchestrator.tora.cli import main

    try:
        code = main(arguments)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip()
