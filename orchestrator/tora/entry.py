"""The ``tora-cosim`` console script's entry: the stop signals handled before anything
heavy is imported.

Importing the command line (argparse, logging, the master's protocol) and then numpy,
fmpy or Dask takes from 50 ms to a second; until a handler exists, SIGTERM and SIGHUP
end the process by their default action (exit 143 or 129, no message) and Ctrl-C shows
a KeyboardInterrupt traceback from whatever module was being imported.  So this module
imports only what the interpreter has loaded already (``_signal`` is built in) and
installs :func:`_stop_now` for SIGINT, SIGTERM and SIGHUP first: nothing has been
written yet, so stopping means one line and exit 130 at once.  The command line then
turns the signals into KeyboardInterrupt for the work (:func:`orchestrator.tora.cli.main`),
and when it returns they stop at once again, so a signal during the interpreter's
shutdown is answered the same way.  Only what runs before the console script imports
this module is out of reach: the interpreter's start and the ``import re`` of pip's
script template (see docs/errors.md).  (No ``from __future__`` import either: that is one
module more to load before the handlers.)
"""

import _signal
import os
import sys

__all__ = ["main"]

#: The signals that stop every command, with the names the message uses.
STOP_SIGNALS = {_signal.SIGINT: "SIGINT", _signal.SIGTERM: "SIGTERM", _signal.SIGHUP: "SIGHUP"}
EXIT_INTERRUPTED = 130


def _stop_now(number: int, frame: object) -> None:
    """Outside the command's work: one line and exit 130 without unwinding (nothing to
    keep or clean up; an exception raised here could surface as a traceback from an
    import or an exit handler)."""
    os.write(2, f"tora-cosim: interrupted (stopped by signal {STOP_SIGNALS[number]})\n".encode())
    os._exit(EXIT_INTERRUPTED)


def main(argv: list[str] | None = None) -> int:
    """Install :func:`_stop_now`, then run the command line (imported only now)."""
    for number in STOP_SIGNALS:
        _signal.signal(number, _stop_now)
    from .cli import main as command

    code = command(argv)
    for stream in (sys.stdout, sys.stderr):  # what the command printed, before a late signal could drop it
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    # The interpreter's shutdown collects garbage over every object a command made
    # (numpy, pandas, matplotlib, the figures): 0.3 to 1 s after an interrupted
    # reproduce.  Objects moved to the permanent generation are freed by reference
    # counting all the same and never scanned again.
    import gc

    gc.freeze()
    return code

