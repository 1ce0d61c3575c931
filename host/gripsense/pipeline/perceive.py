"""From one RGB-D frame to a grasp: mask, point cloud, one clean-up, vacuum decision, else the jaws, else refuse.

The cleaned cloud (`perception.cloud_filter`) feeds both decisions, so the cup and the jaws judge the
same object. When no flat face takes the cup and the object is wider than the jaws open, there is no
grasp: the result says "cannot pick" and why, and nothing moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense import vacuum
from gripsense.arm.pose import Pose
from gripsense.camera import Frame
from gripsense.grasp.fit import JawGeometry, narrowest, too_wide_reason
from gripsense.perception.cloud_filter import CloudFilterParams, clean_object_cloud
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
    filtering: dict = field(default_factory=dict)   # what the cloud filter removed (CleanCloud.summary)


def perceive(frame: Frame, T_base_camera: np.ndarray, timings: dict, *, detector: str | None = None,
             grasp_model=None, vacuum_params: vacuum.VacuumParams = vacuum.VacuumParams(),
             mask: np.ndarray | None = None, jaw: JawGeometry = JawGeometry(),
             cloud_filter: CloudFilterParams = CloudFilterParams()) -> Perception:
    """Run the decision on one frame; timings[stage] gets each stage's seconds.

    `mask` (H,W bool) skips the segmenter when the caller has already found the target."""
    from gripsense.pipeline.stages import timed

    if mask is None:
        with timed(timings, "mask"):
            mask = segment(frame, checkpoint=detector)
    if int(mask.sum()) < MIN_MASK_PIXELS:
        raise NoObjectFound(f"no object found: the mask has {int(mask.sum())} pixels")
    with timed(timings, "point_cloud"):
        cleaned = clean_object_cloud(voxel_downsample(object_cloud(frame, mask, T_base_camera), CLOUD_VOXEL_M),
                                     cloud_filter)
    cloud = cleaned.points
    with timed(timings, "vacuum_decision"):
        decision = vacuum.check(cloud, vacuum_params, viewpoint=T_base_camera[:3, 3])
    found = (frame, T_base_camera, mask, cloud, decision)
    if decision.suitable:
        plane = decision.planes[decision.chosen]
        grasp = Pose(np.asarray(decision.grasp_point, float), Rotation.from_matrix(plane.R_base_tool))
        info = {"position_m": grasp.position_m.tolist(), "quaternion_wxyz": grasp.quaternion_wxyz().tolist(),
                "source": "vacuum_pca"}
        return Perception(*found, "vacuum", grasp, info, decision.reason, cleaned.summary())
    width, _ = narrowest(cloud) if len(cloud) else (0.0, 0.0)
    if width > jaw.max_width_m:
        reason = f"cannot pick: {too_wide_reason(width, jaw)}, and no flat face fits the cup ({decision.reason})"
        return Perception(*found, "none", None, {"narrowest_width_m": round(width, 5)}, reason, cleaned.summary())
    from gripsense.grasp.predict import predict_grasp
    with timed(timings, "grasp_network"):
        prediction = predict_grasp(cloud, model=grasp_model, jaw=jaw)
    grasp = Pose.from_quaternion_wxyz(prediction.position_m, prediction.quaternion_wxyz)
    info = {"position_m": prediction.position_m.tolist(), "quaternion_wxyz": prediction.quaternion_wxyz.tolist(),
            "source": prediction.source, "closing_width_m": round(prediction.closing_width_m, 5),
            "adjustments": list(prediction.adjustments)}
    return Perception(*found, "parallel", grasp, info, decision.reason, cleaned.summary())
