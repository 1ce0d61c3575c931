"""Workspace safety: the one check every pose passes before it is sent to an arm or accepted in a plan."""

from __future__ import annotations

from gripsense.arm.pose import Pose
from gripsense.config.cell import WorkspaceConfig


def pose_violation(tcp: Pose, flange: Pose, workspace: WorkspaceConfig) -> str | None:
    """Why the arm must not go to this pose (TCP and flange in the base frame); None if it may.

    Both the tool tip and the wrist stay inside the workspace box; the TCP keeps
    `table_clearance_m` above the table top (z = 0) and the flange `flange_clearance_m`.
    """
    why = workspace.violation(tcp.position_m)
    if why:
        return f"the TCP is outside the workspace box ({why})"
    why = workspace.violation(flange.position_m)
    if why:
        return f"the flange is outside the workspace box ({why})"
    if tcp.position_m[2] < workspace.table_clearance_m - 1e-9:
        return (f"the TCP at z = {tcp.position_m[2]:.3f} m is closer to the table than the clearance "
                f"{workspace.table_clearance_m:.3f} m")
    if flange.position_m[2] < workspace.flange_clearance_m - 1e-9:
        return (f"the flange at z = {flange.position_m[2]:.3f} m is closer to the table than the clearance "
                f"{workspace.flange_clearance_m:.3f} m")
    return None
