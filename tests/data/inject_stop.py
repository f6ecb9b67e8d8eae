"""python inject_stop.py PLACE ARGS...: the console script's entry with ARGS, and SIGHUP raised
at the first Python call of PLACE once the command line's own handler is in place:

* ``weakref-callback``: importlib's module-lock weakref callback (``cb``), where an exception
  is only reported as unraisable;
* ``elementtree-accelerator``: the import of ``pyexpat`` that the init of ``_elementtree`` (a C
  extension) makes: the KeyboardInterrupt comes out of the init as an ImportError, which
  ``xml.etree.ElementTree`` takes for a missing accelerator (``except ImportError: pass``).

Each swallowed the stop's KeyboardInterrupt before (tests/reliability/test_reliability_cli.py).
If PLACE never came, it says so on stderr and exits 3: the premise of the test is gone.
"""

import signal
import sys

PLACES = {
    "weakref-callback": lambda frame: frame.f_code.co_name == "cb" and "importlib._bootstrap" in frame.f_code.co_filename,
    "elementtree-accelerator": lambda frame: _modules_being_loaded(frame)[:2] == ["pyexpat", "_elementtree"],
}


def _modules_being_loaded(frame) -> list[str]:
    """The modules whose import runs below frame, innermost first."""
    names = []
    while frame is not None:
        if frame.f_code.co_name == "_find_and_load" and "importlib._bootstrap" in frame.f_code.co_filename:
            names.append(frame.f_locals.get("name"))
        frame = frame.f_back
    return names


def main() -> int:
    name, arguments = sys.argv[1], sys.argv[2:]
    place = PLACES[name]
    injected = []

    def tracer(frame, event, arg):
        handler = signal.getsignal(signal.SIGHUP)
        if getattr(handler, "__qualname__", "") == "_interrupt" and place(frame):
            sys.settrace(None)
            injected.append(True)
            signal.raise_signal(signal.SIGHUP)
        return None

    sys.argv = ["tora-cosim", *arguments]
    sys.settrace(tracer)
    from orchestrator.tora.entry import main as entry

    code = entry()
    sys.settrace(None)
    if not injected:
        print(f"inject_stop.py: no call of {name} came once the handler was in place", file=sys.stderr)
        return 3
    return code


if __name__ == "__main__":
    sys.exit(main())
