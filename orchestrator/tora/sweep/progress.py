"""The sweep's progress line on a terminal."""

from __future__ import annotations

import sys
import time as clock
from typing import IO

__all__ = ["SweepProgress"]


class SweepProgress:
    """'sweep [#####-----] 4/8 runs, 1 failed, 6.0 s elapsed, ~6.0 s left' on a terminal
    (stderr); the estimate counts only the runs done by this sweep, from their start."""

    def __init__(self, total: int, enabled: bool = True, stream: IO[str] | None = None, width: int = 30) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.total = max(total, 1)
        self.width = width
        self.start(0)

    def start(self, reused: int) -> None:
        """The runs are submitted now; ``reused`` of them were done before."""
        self.began = clock.monotonic()
        self.reused = reused
        self.update(reused, 0)

    def update(self, done: int, failed: int, reused: int | None = None) -> None:
        """``done`` runs of the plan have rows, ``reused`` of them (if given) from before."""
        if reused is not None:
            self.reused = reused
        if not self.enabled:
            return
        elapsed = clock.monotonic() - self.began
        fraction = done / self.total
        filled = int(fraction * self.width)
        new = done - self.reused
        left = f", ~{elapsed / new * (self.total - done):.1f} s left" if new > 0 and done < self.total else ""
        self.stream.write(f"\rsweep [{'#' * filled}{'-' * (self.width - filled)}] {done}/{self.total} runs, "
                          f"{failed} failed, {elapsed:.1f} s{left}   ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
