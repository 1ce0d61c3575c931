"""The arm: Pose, the Arm interface, and its real (XArmAPI) and simulated Lite 6 implementations."""

from __future__ import annotations

from gripsense.arm.errors import ArmError, UnsafeMotionError
from gripsense.arm.interface import FLANGE_TOOL, Arm
from gripsense.arm.pose import Pose

__all__ = ["Arm", "ArmError", "FLANGE_TOOL", "Pose", "UnsafeMotionError", "open_arm"]


def open_arm(cell, driver: str | None = None) -> Arm:
    """The arm the cell file names (`[arm] driver`), not yet connected; `driver` overrides it."""
    driver = driver or cell.arm.driver
    if driver == "sim":
        from gripsense.arm.sim import SimulatedLite6
        return SimulatedLite6.from_cell(cell)
    if driver == "xarm":
        from gripsense.arm.xarm_lite6 import XArmLite6
        return XArmLite6.from_cell(cell)
    from gripsense.errors import ConfigError
    raise ConfigError(f"arm driver {driver!r} is unknown; use 'sim' or 'xarm'")
