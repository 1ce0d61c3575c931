"""Where to look from when the target runs out of the image: the camera moved over its hidden part.

Beyond the paper. When the target's mask touches the image edge, the decision would be made
on part of the object (a box half in view gives a 5 cm circle instead of 9 cm and a grasp
3 cm off centre). `recapture_view` keeps the camera's orientation and height and slides it
so that its optical axis passes through the visible part's centroid pushed towards the cut
(by default all the way to the cut edge: the part that was in view stays in view as long as
it is narrower than half the image, and the part beyond the edge comes into view).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.camera.frame import Frame
from gripsense.errors import InputError
from gripsense.perception.segment import edge_contact

MAX_RECAPTURES = 2          # captures after the first one, at most
PUSH_TO_EDGE = 1.0          # share of the way from the visible centroid to the cut edge


@dataclass
class RecaptureView:
    """The camera pose to capture again from, and how it was chosen."""

    T_base_camera: np.ndarray     # 4x4, the new camera pose (same orientation and height)
    shift_m: np.ndarray           # (3,) base-frame translation of the camera, z = 0
    aim_px: tuple[float, float]   # (u, v) in the old image that the new optical axis passes through
    aim_base_m: np.ndarray        # (3,) that point on the object, base frame
    centroid_px: tuple[float, float]   # the visible part's centroid (u, v)


def recapture_view(frame: Frame, mask: np.ndarray, T_base_camera: np.ndarray,
                   push: float = PUSH_TO_EDGE) -> RecaptureView:
    """The camera pose, at the same height and orientation, whose optical axis passes through the
    visible part's centroid pushed `push` of the way towards where the mask leaves the image."""
    mask = np.asarray(mask, dtype=bool)
    T = np.asarray(T_base_camera, dtype=float)
    if T.shape != (4, 4):
        raise InputError(f"T_base_camera has shape {T.shape}: expected a 4x4 transform")
    if not 0.0 < push <= 2.0:
        raise InputError(f"push {push} is outside (0, 2]: give the share of the way to the cut edge")
    contact = edge_contact(mask, frame.depth_m)
    if not contact.cut:
        raise InputError("the target is not cut by the image edge: there is nothing to recapture")
    valid = mask & np.isfinite(frame.depth_m) & (frame.depth_m > 0)
    if not valid.any():
        raise InputError("the target's mask has no depth: cannot place the camera over it")
    v, u = np.nonzero(mask)
    centroid = np.array([u.mean(), v.mean()])
    edge = contact.pixels.mean(axis=0)
    aim = centroid + push * (edge - centroid)
    # The aimed point at the visible part's typical depth, in the base frame.
    z = float(np.median(frame.depth_m[valid]))
    intr = frame.intrinsics
    p_cam = np.array([(aim[0] - intr.cx) / intr.fx * z, (aim[1] - intr.cy) / intr.fy * z, z])
    p_base = T[:3, :3] @ p_cam + T[:3, 3]
    # Where the optical axis meets the horizontal plane through that point now; a horizontal
    # slide of the camera slides that meeting point by the same amount.
    axis = T[:3, 2]
    if abs(axis[2]) < 1e-3:
        raise InputError("the camera looks horizontally: a slide at the same height cannot aim it at the target")
    t = (p_base[2] - T[2, 3]) / axis[2]
    meets = T[:3, 3] + t * axis
    shift = np.array([p_base[0] - meets[0], p_base[1] - meets[1], 0.0])
    T_new = T.copy()
    T_new[:3, 3] += shift
    return RecaptureView(T_new, shift, (float(aim[0]), float(aim[1])), p_base, (float(centroid[0]), float(centroid[1])))
