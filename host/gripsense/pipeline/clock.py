"""Time for the pick: wall time on the bench, the simulated arm's clock in simulation.

In simulation the arm, the physics and the firmware each keep simulated time. The arm moves
first (its moves take simulated time), then `sync()` advances the gripper board to the arm's
clock and waits until everything the board sent up to then has been read, so that the pipeline's
decisions never depend on thread timing.

The Python board answers a request at once; the AVR image in simavr answers after the frame has
crossed the simulated UART and its main loop has run (a few ms of board time), so its board runs
that far ahead of the arm's clock until the next `sync()` owes it less. `catch_up()` moves the
arm's clock to the board's instead (the host waited for those replies): the MuJoCo rig calls it
before each move, so a move planned in the world's milliseconds ends when the arm's clock says.
"""

from __future__ import annotations

import time
from typing import Protocol


HEARTBEAT_MS = 250


class Clock(Protocol):
    """What the pick needs of time; WallClock and SimClock provide it."""

    def now(self) -> float: ...
    def wait(self, seconds: float) -> None: ...
    def sync(self) -> None: ...


class WallClock:
    """The bench: real time; nothing to synchronise."""

    def now(self) -> float:
        return time.monotonic()

    def wait(self, seconds: float) -> None:
        time.sleep(seconds)

    def sync(self) -> None:
        pass


class SimClock:
    """The arm's simulated time drives the board: `board.advance(seconds)` runs physics and firmware."""

    def __init__(self, arm, board, link):
        self.arm, self.board, self.link = arm, board, link
        self._board_t = arm.time_s()

    def now(self) -> float:
        return self.arm.time_s()

    def wait(self, seconds: float) -> None:
        self.arm.sleep(seconds)
        self.sync()

    def sync(self) -> None:
        # In chunks, with a heartbeat after each, as the bench link's heartbeat thread does: a long
        # move must not look like a silent host to the board.
        while (lag := self.arm.time_s() - self._board_t) >= 0.0005:
            samples = min(round(lag * 1000), HEARTBEAT_MS)
            self.board.advance(samples / 1000.0)
            self._board_t += samples / 1000.0
            self.link.heartbeat()
        # A reply comes after every frame the board queued before it, so once this heartbeat is
        # answered all earlier telemetry and events have been dispatched.
        self.link.heartbeat()

    def catch_up(self) -> None:
        """The arm's clock to the board's where replies ran the board ahead (`board.ahead_s`;
        none on the Python board); then board and arm stand at the same time."""
        self.sync()
        ahead = getattr(self.board, "ahead_s", 0.0)
        if ahead >= 0.0005:
            self.arm.sleep(ahead)
            self.board.advance(ahead)       # owed already: the board does not step
            self._board_t += ahead
