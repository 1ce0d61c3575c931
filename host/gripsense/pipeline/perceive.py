"""From one RGB-D frame to a grasp: mask, point cloud, vacuum decision, else the grasp network."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense import vacuum
from gripsense.arm.pose import Pose
from gripsense.camera import Frame
from gripsense.perception.pointcloud import object_cloud, voxel_downsample
from gripsense.perception.segment import segment

MIN_MASK_PIXELS = 50
CLOUD_VOXEL_M = 0.002     # keeps the decision fast on 20-40k-point clouds without losing a face


class NoObjectFound(Exception):
    """Perception found nothing to pick (a result, not an error)."""


@dataclass
class Perception:
    frame: Frame
    T_base_camera: np.ndarray
    mask: np.ndarray
    cloud: np.ndarray
    decision: vacuum.VacuumDecision
    tool: str                 # "vacuum", "parallel", or "none" (cannot pick: `reason` says why)
    grasp: Pose | None        # TCP pose of that tool at the grasp, base frame (None for "none")
    grasp_info: dict
    reason: str = ""          # why the tool was chosen, or why the object cannot be picked


def perceive(frame: Frame, T_base_camera: np.ndarray, timings: dict, *, detector: str | None = None,
             grasp_model=None, vacuum_params: vacuum.VacuumParams = vacuum.VacuumParams(),
             mask: np.ndarray | None = None) -> Perception:
    """Run the paper's decision on one frame; timings[stage] gets each stage's seconds.

    `mask` (H,W bool) skips the segmenter when the caller has already found the target."""
    from gripsense.pipeline.stages import timed

    if mask is None:
        with timed(timings, "mask"):
            mask = segment(frame, checkpoint=detector)
    if int(mask.sum()) < MIN_MASK_PIXELS:
        raise NoObjectFound(f"no object found: the mask has {int(mask.sum())} pixels")
    with timed(timings, "point_cloud"):
        cloud = voxel_downsample(object_cloud(frame, mask, T_base_camera), CLOUD_VOXEL_M)
    with timed(timings, "vacuum_decision"):
        decision = vacuum.check(cloud, vacuum_params, viewpoint=T_base_camera[:3, 3])
    if decision.suitable:
        plane = decision.planes[decision.chosen]
        grasp = Pose(np.asarray(decision.grasp_point, float), Rotation.from_matrix(plane.R_base_tool))
        info = {"position_m": grasp.position_m.tolist(), "quaternion_wxyz": grasp.quaternion_wxyz().tolist(),
                "source": "vacuum_pca"}
        return Perception(frame, T_base_camera, mask, cloud, decision, "vacuum", grasp, info, decision.reason)
    from gripsense.grasp.predict import predict_grasp
    with timed(timings, "grasp_network"):
        prediction = predict_grasp(cloud, model=grasp_model)
    grasp = Pose.from_quaternion_wxyz(prediction.position_m, prediction.quaternion_wxyz)
    info = {"position_m": prediction.position_m.tolist(), "quaternion_wxyz": prediction.quaternion_wxyz.tolist(),
            "source": prediction.source}
    return Perception(frame, T_base_camera, mask, cloud, decision, "parallel", grasp, info, decision.reason)
