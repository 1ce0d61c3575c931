"""How hard the board may squeeze this object: a lower force limit for open, thin-walled containers.

The paper's firmware closes to contact (0.4 N) and then compensates in 5° steps; a heavy, slippery
bottle needs that, but a paper cup buckles at about 4 N across its wall, and one step too many
crushes it. The board's `max_grip_force_mn` stops closing and compensating at a summed force, so
the host lowers it for an object that looks like an open container: seen from above, part of the
surface inside its rim lies well below the rim (one sees into it). With a Mask R-CNN class this
could come from the label; this test needs only the cloud.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay, QhullError

RIM_BAND_M = 0.006       # the rim: points this close below the highest point
INSIDE_DEPTH_M = 0.02    # "well below the rim"
INSIDE_SHARE = 0.15      # of the points within the rim's outline
OUTLINE_SCALE = 0.8      # shrink the outline about its centre: side walls seen in perspective lie on
                         # the outline's edge, and depth noise puts half of them inside


def looks_like_open_container(points_base: np.ndarray) -> bool:
    """True when the cloud (N,3 m, base frame, z up) shows the inside of an open container."""
    cloud = np.asarray(points_base, dtype=float)
    if len(cloud) < 50:
        return False
    top = float(np.percentile(cloud[:, 2], 99.5))
    rim = cloud[cloud[:, 2] >= top - RIM_BAND_M]
    if len(rim) < 20:
        return False
    centre = rim[:, :2].mean(axis=0)
    try:
        outline = Delaunay(centre + OUTLINE_SCALE * (rim[:, :2] - centre))
    except QhullError:
        return False
    inside = cloud[outline.find_simplex(cloud[:, :2]) >= 0]
    if len(inside) == 0:
        return False
    return float(np.mean(inside[:, 2] < top - INSIDE_DEPTH_M)) > INSIDE_SHARE


def max_grip_force_mn(points_base: np.ndarray, gripper_config) -> tuple[int, bool]:
    """(the board's max_grip_force_mn for this object, whether it looked like an open container)."""
    open_container = looks_like_open_container(points_base)
    force_n = gripper_config.open_container_max_force_n if open_container else gripper_config.max_grip_force_n
    return int(round(force_n * 1000)), open_container
