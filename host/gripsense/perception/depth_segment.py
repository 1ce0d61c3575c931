"""A training-free object mask from depth alone: remove the table plane, keep the central blob.

The eye-in-hand camera looks at the table from above, so the largest plane in view is the
table. Everything standing more than `min_height_m` above it is foreground; connected
components of the foreground (after a small opening that drops speckle) are objects, and
the one nearest the image centre, where the arm pointed the camera, is the target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.camera.frame import Frame
from gripsense.errors import InputError
from gripsense.perception.geometry import ransac_plane
from gripsense.perception.pointcloud import deproject


@dataclass(frozen=True)
class DepthSegmentParams:
    table_distance_m: float = 0.004   # RANSAC threshold for the table: 4 sigma of D435i noise at 0.5 m
    min_height_m: float = 0.006       # above the table by more than this is an object
    min_area_px: int = 150            # smaller components are noise
    plane_samples: int = 6000         # points used to find the table (the plane is then applied to all)
    seed: int = 0


def table_heights(frame: Frame, params: DepthSegmentParams = DepthSegmentParams()) -> np.ndarray:
    """(H,W) height of each pixel's point above the table plane, metres; NaN without depth."""
    depth = frame.depth_m
    valid = np.isfinite(depth) & (depth > 0)
    if valid.sum() < 3:
        raise InputError("frame has no valid depth: check the camera's depth stream and the scene's distance")
    pts = deproject(depth, valid, frame.intrinsics)
    rng = np.random.default_rng(params.seed)
    sample = pts[rng.choice(len(pts), min(params.plane_samples, len(pts)), replace=False)]
    plane = ransac_plane(sample, params.table_distance_m, rng, confidence=0.9999)
    if plane is None:
        raise InputError("no table plane in the depth image: point the camera at the table")
    normal, offset = plane.normal, plane.offset
    if offset < 0:   # the camera (the origin) must be on the positive side: heights above the table > 0
        normal, offset = -normal, -offset
    heights = np.full(depth.shape, np.nan, dtype=np.float32)
    heights[valid] = pts @ normal + offset
    return heights


def depth_segment(frame: Frame, params: DepthSegmentParams = DepthSegmentParams()) -> np.ndarray:
    """(H,W) bool mask of the object nearest the image centre; all False when none stands on the table."""
    import cv2

    heights = table_heights(frame, params)
    with np.errstate(invalid="ignore"):
        fg = (heights > params.min_height_m).astype(np.uint8)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    no_depth = ~np.isfinite(heights)
    # Depth edges inside an object (a cup's rim against its inside) leave rings of pixels
    # without depth that would cut it into pieces: bridge gaps of a few pixels first.
    bridged = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, np.ones((7, 7), np.uint8)) & (fg | no_depth)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(bridged.astype(np.uint8), connectivity=8)
    h, w = fg.shape
    best, best_dist = None, np.inf
    for k in range(1, count):
        if stats[k, cv2.CC_STAT_AREA] < params.min_area_px:
            continue
        dist = np.hypot(centroids[k, 0] - (w - 1) / 2, centroids[k, 1] - (h - 1) / 2)
        if dist < best_dist:
            best, best_dist = k, dist
    if best is None:
        return np.zeros((h, w), dtype=bool)
    mask = ((labels == best) & (fg > 0)).astype(np.uint8)
    # Holes without depth inside the object belong to it; so does a one-pixel rim of
    # depth-less pixels, where the stereo match failed on the object's own edge.
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    grown = cv2.dilate(filled, np.ones((3, 3), np.uint8)).astype(bool) & no_depth
    return filled.astype(bool) | grown
