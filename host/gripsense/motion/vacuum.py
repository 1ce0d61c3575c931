"""Vacuum approach: descend slowly along the cup's axis until the seal is seen, or a maximum depth.

The seal comes from whoever watches the pressure (the gripper firmware's seal event in the
pipeline; any callable in tests). The paper stops when the gauge pressure passes -60 kPa.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gripsense.arm.interface import Arm
from gripsense.arm.pose import Pose
from gripsense.config.cell import VacuumConfig


@dataclass(frozen=True)
class VacuumApproachResult:
    sealed: bool
    stop_pose: Pose
    depth_m: float        # how far past the start the cup travelled
    duration_s: float

    def to_dict(self) -> dict:
        return {"sealed": self.sealed, "depth_m": self.depth_m, "duration_s": self.duration_s,
                "stop_pose": self.stop_pose.to_dict()}


def vacuum_approach(arm: Arm, deepest: Pose, seal_seen: Callable[[], bool], config: VacuumConfig,
                    pump_on: bool = True) -> VacuumApproachResult:
    """From the arm's current TCP pose, move straight towards `deepest` at the approach speed,
    polling `seal_seen()` every `config.poll_s`; stop at the seal. The pump is switched on
    first (the seal needs suction). Returns where it stopped and whether it sealed; without
    a seal the pump stays on and the caller decides (normally: retreat and report)."""
    start = arm.get_pose()
    t0 = arm.time_s()
    if pump_on:
        arm.set_vacuum(True)
    sealed = arm.move_linear_until(deepest, config.approach_speed_m_s, seal_seen, poll_s=config.poll_s)
    stop = arm.get_pose()
    return VacuumApproachResult(sealed=sealed, stop_pose=stop,
                                depth_m=float(((stop.position_m - start.position_m) @ start.axis(2))),
                                duration_s=arm.time_s() - t0)
