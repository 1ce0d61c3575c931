"""Stage timing and the progress lines a person watches while a pick runs."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager


@contextmanager
def timed(timings: dict, stage: str):
    """Add the wall time of the block to timings[stage] (seconds)."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[stage] = timings.get(stage, 0.0) + time.perf_counter() - t0


class Progress:
    """Prints one line per event to stderr (stdout stays clean for --json) and keeps them for the log."""

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.lines: list[str] = []

    def __call__(self, text: str) -> None:
        self.lines.append(text)
        if not self.quiet:
            print(f"gripsense: {text}", file=self.stream, flush=True)
