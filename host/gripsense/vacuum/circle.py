"""Circles on a planar face (2-D, metres): at the hull's centre, the largest inside, and on real surface.

The paper puts the circle at the centre of the convex hull's x/y extents and grows it to the
nearest hull edge. `largest_in_hull` solves the Chebyshev-centre linear programme instead.
`SupportGrid` rasterises the face's points so that a circle can be limited to where surface
was measured: the Euclidean distance transform of the occupied cells is, at every cell, the
radius of the largest disc of measured surface centred there.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError


def hull_of(points2d: np.ndarray) -> ConvexHull | None:
    """The 2-D convex hull, or None when the points are too few or collinear."""
    if len(points2d) < 3:
        return None
    try:
        return ConvexHull(points2d)
    except QhullError:
        return None


def extents_centre(hull: ConvexHull) -> np.ndarray:
    """The paper's centre: the mean of the maximum and minimum hull vertex in x and in y."""
    v = hull.points[hull.vertices]
    return (v.max(axis=0) + v.min(axis=0)) / 2


def radius_in_hull(hull: ConvexHull, centre: np.ndarray) -> float:
    """Distance from `centre` to the nearest hull edge; 0 when the centre lies outside."""
    # Qhull's equations are unit outward normals a and offsets b with a·x + b <= 0 inside.
    slack = -(hull.equations[:, :2] @ centre + hull.equations[:, 2])
    return float(max(0.0, slack.min()))


def largest_in_hull(hull: ConvexHull) -> tuple[np.ndarray, float]:
    """Centre and radius of the largest circle inside the hull (Chebyshev centre, by LP)."""
    a, b = hull.equations[:, :2], hull.equations[:, 2]
    # maximise r subject to a·c + r <= -b (|a| = 1); variables (cx, cy, r).
    res = linprog(c=[0, 0, -1], A_ub=np.hstack([a, np.ones((len(a), 1))]), b_ub=-b,
                  bounds=[(None, None), (None, None), (0, None)], method="highs")
    if not res.success:
        return extents_centre(hull), 0.0
    return res.x[:2], float(res.x[2])


OCCUPANCY = 6.0    # mean points per support-grid cell
LARGEST_TOLERANCE_M = 0.002   # discs this close to the largest radius are as good: take the central one


class SupportGrid:
    """Occupancy of the face's 2-D points on a square grid, and the distance to unmeasured cells."""

    def __init__(self, points2d: np.ndarray, cell_m: float | None = None, area_m2: float | None = None):
        import cv2

        if cell_m is None:
            # Cells that hold six points on average: even randomly thinned points leave a
            # cell of real surface empty with probability e^-6, and the closing fills those,
            # so only real gaps stay empty. The density is taken over the hull's area.
            if area_m2 is None:
                hull = hull_of(points2d)
                area_m2 = hull.volume if hull is not None else 0.0
            cell_m = max(float(np.sqrt(OCCUPANCY * max(area_m2, 1e-12) / len(points2d))), 2e-4)
        self.cell_m = cell_m
        self.origin = points2d.min(axis=0) - 2 * cell_m
        ij = np.floor((points2d - self.origin) / cell_m).astype(int)
        shape = ij.max(axis=0) + 3
        occupied = np.zeros((shape[1], shape[0]), dtype=np.uint8)   # rows: y, columns: x
        occupied[ij[:, 1], ij[:, 0]] = 1
        # Close single-cell gaps (drop-outs, sampling) without bridging real holes.
        occupied = cv2.morphologyEx(occupied, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        self.occupied = occupied.astype(bool)
        # Distance (in cells) from each occupied cell centre to the nearest empty cell centre;
        # the surface edge lies half a cell before that centre.
        dist = cv2.distanceTransform(occupied, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        self.radius_m = np.maximum(dist - 0.5, 0.0) * cell_m

    def radius_at(self, centre: np.ndarray) -> float:
        """Radius of the largest disc of measured surface centred at `centre`."""
        j, i = np.floor((np.asarray(centre) - self.origin) / self.cell_m).astype(int)
        if not (0 <= i < self.radius_m.shape[0] and 0 <= j < self.radius_m.shape[1]):
            return 0.0
        return float(self.radius_m[i, j])

    def largest(self, hull: ConvexHull, prefer: np.ndarray | None = None,
                tolerance_m: float = LARGEST_TOLERANCE_M) -> tuple[np.ndarray, float]:
        """Centre and radius of the largest disc of measured surface that also lies inside `hull`.

        Discs within `tolerance_m` of the largest count as equal, and of those the one nearest
        `prefer` (the face's centroid: the cup then pulls nearest the centre of mass) wins: a
        rectangle's largest discs slide along its length, and the middle one is the grasp."""
        rows, cols = np.nonzero(self.radius_m > 0)
        if len(rows) == 0:
            return extents_centre(hull), 0.0
        centres = self.origin + (np.stack([cols, rows], axis=1) + 0.5) * self.cell_m
        slack = -(centres @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1)   # to the nearest edge
        r = np.minimum(self.radius_m[rows, cols], np.maximum(slack, 0.0))
        k = int(np.argmax(r))
        if prefer is not None:
            near_best = np.nonzero(r >= r[k] - tolerance_m)[0]
            k = int(near_best[np.argmin(np.linalg.norm(centres[near_best] - prefer, axis=1))])
        return centres[k], float(r[k])
