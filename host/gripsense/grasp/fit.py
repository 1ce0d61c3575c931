"""Does the object fit between the jaws? Its width across each closing direction, and the narrowest.

The parallel jaw opens `JawGeometry.opening_m` (100 mm, the gripper's full travel); each jaw must
pass the object with `clearance_m` to spare on the way down, so an object fits across a closing
axis when its extent there is at most opening - 2 x clearance. Widths are measured on the object's
cloud seen along the approach (its footprint, base frame), between the 0.5th and 99.5th
percentiles of the points' projections, so a stray point the cloud filter missed does not widen
the object, while a 14 cm ball still measures about 13.5 cm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripsense.errors import ConfigError

_LOW, _HIGH = 0.5, 99.5
_YAW_STEP_RAD = math.radians(1.0)


@dataclass(frozen=True)
class JawGeometry:
    """The parallel jaw as the grasp planner needs it (metres); the cell's [gripper] section sets it."""

    opening_m: float = 0.100      # full opening (emulator.actuator.OPEN_GAP_M; measure yours)
    clearance_m: float = 0.005    # each jaw passes the object by this much (assumption: 2-3 sigma of
                                  # the grasp position error plus the pads' silicone)
    pad_height_m: float = 0.044   # pad 44 mm tall, 30 mm wide (emulator.physics)
    pad_width_m: float = 0.030
    pad_setback_m: float = 0.002  # the finger's face behind the pad's: the pad's thickness (world.gripper)
    palm_above_tcp_m: float = 0.150   # the palm's underside above the TCP (the pads' centre): the cell's
                                      # 175 mm TCP offset less ~25 mm of servo and mount (assumption, as
                                      # world.scene.PALM_Z_M builds the fingers); what is above the pads
                                      # and narrower than the opening passes between the fingers up to it
    palm_clearance_m: float = 0.010   # the palm stays this far above the object's top (assumption: the
                                      # top's percentile height and the arm's position error, 2-3 mm each,
                                      # with the object's lean while the jaws close)

    def __post_init__(self):
        if not (self.palm_above_tcp_m > self.palm_clearance_m >= 0):
            raise ConfigError(f"jaw: palm {self.palm_above_tcp_m} m above the TCP with {self.palm_clearance_m} m "
                              "clearance is invalid: the palm must stand above the TCP by more than its clearance")
        if not (self.opening_m > 0 and self.clearance_m >= 0 and 2 * self.clearance_m < self.opening_m):
            raise ConfigError(f"jaw opening {self.opening_m} m with clearance {self.clearance_m} m is invalid: "
                              "give a positive opening larger than twice the clearance")

    @property
    def max_depth_m(self) -> float:
        """How far below the object's top the TCP can go before the palm meets the top."""
        return self.palm_above_tcp_m - self.palm_clearance_m

    @property
    def max_width_m(self) -> float:
        """The widest object the jaws can close on."""
        return self.opening_m - 2 * self.clearance_m


def width_across(points_base: np.ndarray, closing_axis: np.ndarray, approach: np.ndarray) -> float:
    """The object's extent (m) along `closing_axis`, measured across `approach`."""
    c = np.asarray(closing_axis, dtype=float)
    a = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
    c = c - (c @ a) * a
    c /= max(np.linalg.norm(c), 1e-12)
    proj = np.asarray(points_base, dtype=float) @ c
    return float(np.percentile(proj, _HIGH) - np.percentile(proj, _LOW))


def narrowest(points_base: np.ndarray) -> tuple[float, float]:
    """(width_m, closing_yaw_rad) of the narrowest horizontal extent of the object seen from above."""
    xy = np.asarray(points_base, dtype=float)[:, :2]
    yaws = np.arange(0.0, math.pi, _YAW_STEP_RAD)
    dirs = np.stack([np.cos(yaws), np.sin(yaws)], axis=1)
    proj = xy @ dirs.T
    widths = np.percentile(proj, _HIGH, axis=0) - np.percentile(proj, _LOW, axis=0)
    k = int(np.argmin(widths))
    return float(widths[k]), float(yaws[k])


def too_wide_reason(width_m: float, jaw: JawGeometry) -> str:
    return (f"{width_m * 100:.1f} cm wide at its narrowest, the jaws open {jaw.opening_m * 100:.1f} cm "
            f"(at most {jaw.max_width_m * 100:.1f} cm with {jaw.clearance_m * 1000:.0f} mm to spare each side)")
