"""Serve the emulated board on a pseudo-terminal in real time, so any serial program can open it."""

from __future__ import annotations

import os
import select
import time
import tty

from gripsense.emulator.board import BoardOptions, EmulatedBoard

MAX_PENDING_BYTES = 1 << 16   # output nobody reads beyond this is dropped (as a full UART buffer would)


class PtyServer:
    """A pty whose far end is an EmulatedBoard stepped against the wall clock (times `speed`)."""

    def __init__(self, options: BoardOptions, speed: float = 1.0):
        self.board = EmulatedBoard(options)
        self.speed = speed
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)          # no line discipline: every byte passes unchanged
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)
        self._pending = bytearray()
        self.dropped_bytes = 0

    def serve(self, duration_s: float | None = None) -> None:
        """Run until interrupted (or for duration_s of wall time)."""
        start = time.monotonic()
        done = 0
        while duration_s is None or time.monotonic() - start < duration_s:
            ready, _, _ = select.select([self.master], [], [], 0.001)
            if ready:
                try:
                    data = os.read(self.master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                if data:
                    self.board.receive(data)
            due = int((time.monotonic() - start) * 1000.0 * self.speed)
            if due > done:
                n = min(due - done, 100)
                self.board.step(n)
                done += n
            self._flush()

    def _flush(self) -> None:
        self._pending += self.board.read_output()
        if len(self._pending) > MAX_PENDING_BYTES:
            cut = len(self._pending) - MAX_PENDING_BYTES
            self.dropped_bytes += cut
            del self._pending[:cut]
        if self._pending:
            try:
                n = os.write(self.master, bytes(self._pending))
                del self._pending[:n]
            except (BlockingIOError, OSError):
                pass

    def close(self) -> None:
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
