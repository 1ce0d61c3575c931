"""Pose: a rigid transform in metres and a scipy Rotation, with the xArm SDK's mm/degree edge."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.errors import InputError

# The SDK's roll/pitch/yaw are fixed-axis X, Y, Z: R = Rz(yaw) Ry(pitch) Rx(roll). In scipy that
# is the extrinsic sequence "xyz" (lower case).
_XARM_EULER = "xyz"
QUATERNION_NORM_TOL = 1e-3   # |norm - 1| allowed for a quaternion read from a file, config or the CLI


def _finite_vector(values, n: int, what: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what}: expected {n} numbers, got {values!r}") from exc
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: expected {n} finite numbers, got {values!r}")
    return arr


@dataclass(frozen=True, eq=False)  # arrays have no single truth value: compare with distance_to
class Pose:
    """A frame in another frame: `position_m` (3,) in metres and `rotation` (scipy Rotation).

    Composition follows transforms: ``T_a_c = T_a_b @ T_b_c``; ``pose.apply(p)`` maps a point
    given in this frame to the parent frame.
    """

    position_m: np.ndarray
    rotation: Rotation

    def __post_init__(self):
        object.__setattr__(self, "position_m", _finite_vector(self.position_m, 3, "pose position_m"))
        if not isinstance(self.rotation, Rotation) or not self.rotation.single:
            raise InputError("pose rotation: expected a single scipy Rotation")

    # --- constructors -------------------------------------------------------------------------
    @classmethod
    def identity(cls) -> "Pose":
        return cls(np.zeros(3), Rotation.identity())

    @classmethod
    def from_xarm(cls, values_mm_deg) -> "Pose":
        """From the SDK's [x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg]."""
        v = _finite_vector(values_mm_deg, 6, "xArm pose [x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg]")
        return cls(v[:3] / 1000.0, Rotation.from_euler(_XARM_EULER, v[3:], degrees=True))

    @classmethod
    def from_quaternion_wxyz(cls, position_m, quaternion_wxyz) -> "Pose":
        """From a position in metres and a unit quaternion (w, x, y, z), the grasp network's order.

        The norm must be within QUATERNION_NORM_TOL of 1 (rounding is renormalised away); anything
        farther is refused rather than silently normalised, since it means a wrong value or order.
        """
        q = _finite_vector(quaternion_wxyz, 4, "quaternion (w, x, y, z)")
        norm = np.linalg.norm(q)
        if norm < 1e-9:
            raise InputError(f"quaternion (w, x, y, z): zero quaternion {quaternion_wxyz!r} is no rotation")
        if abs(norm - 1.0) > QUATERNION_NORM_TOL:
            raise InputError(f"quaternion (w, x, y, z) {[float(v) for v in q]} has norm {norm:.6g}, not 1 "
                             f"(within {QUATERNION_NORM_TOL:g}): give a unit quaternion")
        return cls(position_m, Rotation.from_quat(q[[1, 2, 3, 0]] / norm))

    @classmethod
    def from_matrix(cls, matrix) -> "Pose":
        """From a 4x4 homogeneous transform (metres)."""
        m = np.asarray(matrix, dtype=float)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise InputError(f"pose matrix: expected a finite 4x4 array, got shape {m.shape}")
        if not np.allclose(m[3], [0, 0, 0, 1], atol=1e-9):
            raise InputError("pose matrix: last row must be [0, 0, 0, 1]")
        r = m[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise InputError("pose matrix: the upper-left 3x3 block is not a rotation")
        return cls(m[:3, 3], Rotation.from_matrix(r))

    @classmethod
    def from_rpy_deg(cls, position_m, rpy_deg) -> "Pose":
        """From metres and the SDK's roll/pitch/yaw in degrees (config files use this)."""
        rpy = _finite_vector(rpy_deg, 3, "roll/pitch/yaw in degrees")
        return cls(position_m, Rotation.from_euler(_XARM_EULER, rpy, degrees=True))

    # --- conversions --------------------------------------------------------------------------
    def to_xarm(self) -> list[float]:
        """[x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg] as `XArmAPI.set_position` takes them."""
        rpy = self.rotation.as_euler(_XARM_EULER, degrees=True)
        return [float(v) for v in np.concatenate([self.position_m * 1000.0, rpy])]

    def rpy_deg(self) -> np.ndarray:
        return self.rotation.as_euler(_XARM_EULER, degrees=True)

    def quaternion_wxyz(self) -> np.ndarray:
        q = self.rotation.as_quat()
        return q[[3, 0, 1, 2]]

    def as_matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.position_m
        return m

    # --- algebra ------------------------------------------------------------------------------
    def __matmul__(self, other: "Pose") -> "Pose":
        if not isinstance(other, Pose):
            return NotImplemented
        return Pose(self.position_m + self.rotation.apply(other.position_m), self.rotation * other.rotation)

    def inverse(self) -> "Pose":
        inv = self.rotation.inv()
        return Pose(-inv.apply(self.position_m), inv)

    def apply(self, points_m) -> np.ndarray:
        """Map points (3,) or (N, 3) from this frame to the parent frame."""
        return self.rotation.apply(points_m) + self.position_m

    def translated(self, offset_m) -> "Pose":
        """The same orientation moved by `offset_m` given in the parent frame."""
        return Pose(self.position_m + np.asarray(offset_m, dtype=float), self.rotation)

    def axis(self, index: int) -> np.ndarray:
        """This frame's x (0), y (1) or z (2) axis in the parent frame."""
        return self.rotation.as_matrix()[:, index]

    def distance_to(self, other: "Pose") -> tuple[float, float]:
        """(translation distance in m, rotation angle in rad) between two poses."""
        return (float(np.linalg.norm(self.position_m - other.position_m)),
                float((self.rotation.inv() * other.rotation).magnitude()))

    def to_dict(self) -> dict:
        return {"position_m": [float(v) for v in self.position_m],
                "quaternion_wxyz": [float(v) for v in self.quaternion_wxyz()],
                "xarm": self.to_xarm()}

    def __repr__(self) -> str:
        x, y, z = self.position_m
        r, p, w = self.rpy_deg()
        return f"Pose(({x:.4f}, {y:.4f}, {z:.4f}) m, rpy=({r:.2f}, {p:.2f}, {w:.2f}) deg)"
