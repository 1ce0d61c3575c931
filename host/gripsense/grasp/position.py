"""Where the TCP goes once the orientation is known: the grasp position rule for a cloud.

The network predicts only the orientation (as in the paper). The position follows the
annotation rule, measured on the cloud: centred between the extremes, along the TCP x and y
axes, of the surface the gripper meets first (the points within TOP_BAND_M of it along the
approach: the top face, a ball's cap, a cup's rim), and along the approach `min(GRASP_DEPTH_M, half the object's depth)` past the
first surface the gripper meets, the depth being the larger of what the cloud shows along the
approach and the top's height above the table (base z = 0, as everywhere in gripsense): a
camera above a tall block sees only its top face. Robust extremes (percentiles) keep stray depth points out.
"""

from __future__ import annotations

import numpy as np

from gripsense.grasp.annotate import GRASP_DEPTH_M
from gripsense.grasp.rotations import to_rotation

_LOW, _HIGH = 2.0, 98.0
# The extremes of the whole cloud are biased: an eye-in-hand camera sees the side facing it,
# so percentiles of all points lean towards the camera by up to a centimetre.
TOP_BAND_M = 0.006


def grasp_position(points_base: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """TCP position (m, base frame) for the grasp orientation q on the cloud."""
    cloud = np.asarray(points_base, dtype=float)
    axes = to_rotation(q_wxyz).as_matrix()          # columns: TCP x, y, z in the base frame
    local = cloud @ axes                            # coordinates along TCP x, y, z
    low = np.percentile(local, _LOW, axis=0)
    high = np.percentile(local, _HIGH, axis=0)
    first_surface = local[:, 2].min()
    band = local[local[:, 2] <= np.percentile(local[:, 2], 0.5) + TOP_BAND_M]
    if len(band) >= 16:
        low[:2] = np.percentile(band[:, :2], _LOW, axis=0)
        high[:2] = np.percentile(band[:, :2], _HIGH, axis=0)
    top_height = max(0.0, float(cloud[:, 2].max()))
    depth = min(GRASP_DEPTH_M, 0.5 * max(high[2] - first_surface, top_height))
    centre_local = np.array([0.5 * (low[0] + high[0]), 0.5 * (low[1] + high[1]), first_surface + depth])
    return axes @ centre_local
