"""Annotating real captures: the object's cloud plus the TCP pose the arm was jogged to.

Record the cloud (the pick pipeline's point cloud of the masked object, saved as .npy in the
base frame), jog the arm until the open jaws straddle the object where it should be gripped,
read the TCP pose the xArm reports (mm and degrees, roll/pitch/yaw fixed-axis XYZ) and pass
both to `gripsense dataset grasp-add`. Units are converted here, at the hardware edge.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.errors import InputError
from gripsense.grasp.annotate import canonical_grasp
from gripsense.grasp.dataset import GraspDataset, check_cloud, resample


def tcp_pose_to_si(pose_mm_deg) -> tuple[np.ndarray, np.ndarray]:
    """(position m, quaternion [w, x, y, z]) from an xArm pose (x, y, z mm, roll, pitch, yaw deg)."""
    pose = np.asarray(pose_mm_deg, dtype=float)
    if pose.shape != (6,) or not np.isfinite(pose).all():
        raise InputError(f"TCP pose: expected 6 finite numbers (x y z mm, roll pitch yaw deg), got {pose.tolist()}")
    # xArm: R = Rz(yaw) Ry(pitch) Rx(roll), i.e. extrinsic x-y-z.
    rotation = Rotation.from_euler("xyz", pose[3:], degrees=True)
    return pose[:3] / 1000.0, rotation.as_quat(scalar_first=True)


def annotated_sample(cloud, tcp_pose_mm_deg, object_name: str, num_points: int, seed: int) -> GraspDataset:
    """A one-sample dataset: the cloud resampled, the grasp made canonical (jaw flip only)."""
    points = resample(check_cloud(cloud, "capture cloud"), num_points, np.random.default_rng(seed))
    position, q = tcp_pose_to_si(tcp_pose_mm_deg)
    return GraspDataset(points[None].astype(np.float32), canonical_grasp(q, 2)[None], position[None],
                        np.array([object_name]), np.array([2]), np.array([0]), np.zeros(1),
                        meta={"generator": "gripsense dataset grasp-add"})
