"""The analytic grasp: principal axes of the cloud's footprint, approach straight down.

The baseline the networks are compared against, and the fallback when no checkpoint is
configured. The jaws close along the footprint's minor principal axis (its narrowest
horizontal extent, as the annotation rule asks); the approach is -base z.
"""

from __future__ import annotations

import numpy as np

from gripsense.grasp.annotate import canonical_grasp, top_down_quaternion
from gripsense.grasp.dataset import check_cloud


def pca_orientation(points_base: np.ndarray) -> np.ndarray:
    """[w, x, y, z] of the top-down grasp closing along the footprint's minor principal axis."""
    cloud = check_cloud(points_base)
    xy = cloud[:, :2] - cloud[:, :2].mean(0)
    _, vectors = np.linalg.eigh(np.cov(xy.T))
    minor = vectors[:, 0]   # eigh sorts eigenvalues ascending
    return canonical_grasp(top_down_quaternion(np.arctan2(minor[1], minor[0])), 2)
