"""The outcome of one pick: what was decided, what happened, how long each stage took."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class PickResult:
    """`gripsense pick --json` prints `to_dict()`; its keys are an interface (README, Pick results)."""

    success: bool
    object: str
    tool: str | None = None                 # "vacuum" | "parallel" | None when no decision was reached
    grasp_pose: dict | None = None          # {"position_m": [x, y, z], "quaternion_wxyz": [w, x, y, z], "source": ...}
    events: list[dict] = field(default_factory=list)   # {"t_s", "kind", ...}: contact, slip, compensation, seal ...
    timings_s: dict[str, float] = field(default_factory=dict)  # per stage
    failure_reason: str | None = None
    vacuum: dict | None = None              # the vacuum decision (suitable, diameter_m, ...)
    states: list[dict] = field(default_factory=list)    # the five arm states as reached: {"name", "t_s", "pose"}
    outcome: dict = field(default_factory=dict)         # simulation truth: placed, dropped, crushed, slid_m, ...
    seed: int | None = None
    run_dir: str | None = None
    # Every capture before the decision: {"t_s", "camera_position_m", "mask_px", "cut_by_edge"};
    # more than one when the target was cut by the image edge and the camera moved over it.
    captures: list[dict] = field(default_factory=list)
    # Times the jaws opened and closed again because a jaw carried less than the contact
    # threshold after the contact (`pipeline.gripper.MAX_REGRIPS`).
    regrips: int = 0
    # The planned arm path (PlanStep.to_dict per step: name, motion, speed, pose); also on a dry run.
    plan: list[dict] = field(default_factory=list)
    dry_run: bool = False                   # planned only: nothing moved (`pick --dry-run`)
    hardware_fault: bool = False            # the pick stopped on a HardwareError (exit status 3)
    board_status: dict | None = None        # the board's board_status at the start (bench): reset cause, settings source
    # The gripper still held the object when the set-down descent began (the host's own sensing: the
    # jaws' forces, the cup's seal; None: the arm never got there). A failed pick that held it then
    # lost it over its slot, where it lies (`clear` keeps that slot taken).
    held_at_set_down: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, default=_plain)


def _plain(x):
    """JSON for numpy scalars and arrays."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON serialisable")
