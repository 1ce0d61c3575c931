"""The clearing rig on the bench: the cell's real Lite 6, RealSense and gripper board (`pipeline.rig.BenchRig`), with no world to ask.

Nothing here knows which object is which, so objects are told apart by where they lie: an object
seen within MATCH_RADIUS_M of one an earlier capture saw is that object (`identify`), named
"object N" in the order they were first chosen. Success is what the pick itself judges on the bench
(contact, held through the lift and transfer by the board's forces, released at the slot); whether
an object then rests on the table or on another is not seen (`on_table` is None). What is left
is counted from the last capture (`seen_left`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.clearing.rig import attempt_cell
from gripsense.pipeline.clock import WallClock
from gripsense.pipeline.rig import BenchRig

MATCH_RADIUS_M = 0.03        # an object this close to where one was seen is that one (as the failure memory)


@dataclass(frozen=True)
class SeenObject:
    """An object the camera found on the bench: a name and where it was first seen."""

    id: int
    name: str
    first_xy_m: tuple[float, float]


class BenchScene:
    """What the bench knows of the scene: the objects seen so far, in the order they were identified."""

    seed = None

    def __init__(self):
        self.objects: list[SeenObject] = []


class RunClock(WallClock):
    """Wall time from the start of the run (attempt times read as in the simulation, from 0)."""

    def __init__(self):
        self._t0 = super().now()

    def now(self) -> float:
        return super().now() - self._t0


class BenchClearingRig(BenchRig):
    """`BenchRig` for a clearing run: each attempt places at its own slot; objects told apart by position."""

    def __init__(self, cell, stack):
        super().__init__(cell, stack)
        self.run_cell = cell
        self.clock = RunClock()
        self.scene = BenchScene()
        self._last_xy: list[np.ndarray] = []          # per seen object: where it was last seen
        self.seen_left: list[np.ndarray] = []          # middles the last capture found in the pick area

    def track(self, middles: list) -> list[int]:
        """The ids of the objects one capture found at `middles` (in the pick area), one id each: the
        nearest object seen before within MATCH_RADIUS_M and not yet taken by this capture, else a new one."""
        ids: list[int] = []
        for m in middles:
            xy = np.asarray(m, float)
            free = [(float(np.hypot(*(xy - p))), k) for k, p in enumerate(self._last_xy) if k not in ids]
            d, k = min(free, default=(np.inf, -1))
            if d >= MATCH_RADIUS_M:
                k = len(self.scene.objects)
                self.scene.objects.append(SeenObject(k, f"object {k + 1}", (float(xy[0]), float(xy[1]))))
                self._last_xy.append(xy)
            self._last_xy[k] = xy
            ids.append(k)
        self.seen_left = [np.asarray(m, float) for m in middles]
        return ids

    def begin_attempt(self, k: int, place_position_m, transfer_height_m: float | None = None,
                      rest_xy_m=None) -> None:
        self.cell = attempt_cell(self.run_cell, place_position_m, transfer_height_m)   # rest_xy_m: no world judges it

    def read_poses(self) -> None:
        pass                                          # nothing tracks the objects between captures

    def on_table(self, k: int) -> bool | None:
        return None                                   # not seen: the camera at the initial pose watches the pick area

    def last_seen_xy(self, k: int) -> np.ndarray:
        return self._last_xy[k]

    def still_in_pick_area(self, k: int) -> bool:
        """Object k is where the last capture found an object."""
        return any(float(np.hypot(*(self._last_xy[k] - m))) < MATCH_RADIUS_M for m in self.seen_left)
