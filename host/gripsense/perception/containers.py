"""What a cloud says about an open, thin-walled container: its inside seen from above, or a cup lying on its side.

Two consumers: the grip force limit (`pipeline.grip_limits`: a paper cup buckles at about 4 N
across its wall) and the grasp height (`grasp.position`: a standing container is gripped at its
rim, whose outer wall below the camera cannot see). With a Mask R-CNN class this could come from
the label; these tests need only the cloud.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, Delaunay, QhullError, cKDTree

RIM_BAND_M = 0.006       # the rim: points this close below the highest point
INSIDE_DEPTH_M = 0.02    # "well below the rim"
INSIDE_SHARE = 0.15      # of the points within the rim's outline
OUTLINE_SCALE = 0.8      # shrink the outline about its centre: side walls seen in perspective lie on
                         # the outline's edge, and depth noise puts half of them inside
RIM_NEIGHBOURS = 3       # a rim point has at least this many others within RIM_NEIGHBOUR_M (across the
RIM_NEIGHBOUR_M = 0.005  # table): a rim is a dense band of 2 mm voxels, and one stray point at the rim's
                         # height would stretch the outline over a bottle's shoulder (0.3 % of strays
                         # made 6 of 8 bottle clouds "open")


def looks_like_open_container(points_base: np.ndarray) -> bool:
    """True when the cloud (N,3 m, base frame, z up) shows the inside of an open container."""
    cloud = np.asarray(points_base, dtype=float)
    if len(cloud) < 50:
        return False
    top = float(np.percentile(cloud[:, 2], 99.5))
    rim = cloud[cloud[:, 2] >= top - RIM_BAND_M]
    if len(rim) < 20:
        return False
    near = cKDTree(rim[:, :2]).query_ball_point(rim[:, :2], RIM_NEIGHBOUR_M, return_length=True)
    rim = rim[near > RIM_NEIGHBOURS]          # the count includes the point itself
    if len(rim) < 20:
        return False
    centre = rim[:, :2].mean(axis=0)
    shrunk = centre + OUTLINE_SCALE * (rim[:, :2] - centre)
    try:
        # triangulated over the hull's corners only: the same region as over every rim point (a
        # box's flat top is thousands of them, and its test took 40 ms), so the same points inside
        outline = Delaunay(shrunk[ConvexHull(shrunk).vertices])
    except QhullError:
        return False
    inside = cloud[outline.find_simplex(cloud[:, :2]) >= 0]
    if len(inside) == 0:
        return False
    return float(np.mean(inside[:, 2] < top - INSIDE_DEPTH_M)) > INSIDE_SHARE


TAPER_BINS = 6            # the outline cut into this many slices along an axis
TAPER_MIN_POINTS = 10     # points a slice needs for its width (5-95th percentile across the axis)
TAPER_MIN_STEP_M = 0.0008  # every slice this much narrower than the last (a lying cup's 2.5-5 mm; noise 0.5 mm)
TAPER_MIN_SHARE = 0.12    # the whole taper, of the widest slice (a cup's bottom is 0.6-0.75 of its rim)
TAPER_MIN_R2 = 0.95       # the widths on a straight line (a cone; a bottle's shoulder is a step)
TAPER_ROUND_SHARE = 0.7   # its top at least this share of its widest slice above the table (a round section)


def taper_widths(xy: np.ndarray, axis_xy: np.ndarray) -> np.ndarray | None:
    """The outline's width across `axis_xy` in TAPER_BINS slices along it (m), or None where a slice
    holds too few points; `xy`: the cloud's x, y about their mean."""
    along, across = xy @ axis_xy, xy @ np.array([-axis_xy[1], axis_xy[0]])
    lo, hi = np.percentile(along, [3, 97])
    edges = np.linspace(lo, hi, TAPER_BINS + 1)
    widths = []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (along >= a) & (along < b)
        if inside.sum() < TAPER_MIN_POINTS:
            return None
        widths.append(float(np.subtract(*np.percentile(across[inside], [95, 5]))))
    return np.array(widths)


def looks_like_lying_cup(points_base: np.ndarray) -> bool:
    """True when the cloud (base frame, z up) shows a cone lying on its side: along one of its
    outline's axes the width shrinks slice by slice on a straight line, by TAPER_MIN_SHARE or more,
    and its top stands about as high as it is wide. A paper cup lying shows no inside from above
    (`looks_like_open_container` misses it), and at the jaws' 20 N one was crushed (16 N, over its
    4.8 N) in a clearing benchmark run. A lying bottle's width is flat and then steps down at its
    shoulder, a can's, box's or pen's is flat, a standing cup's or ball's grows and shrinks."""
    cloud = np.asarray(points_base, dtype=float)
    if len(cloud) < TAPER_BINS * TAPER_MIN_POINTS:
        return False
    xy = cloud[:, :2] - cloud[:, :2].mean(axis=0)
    top = float(np.percentile(cloud[:, 2], 99.5))
    for axis in np.linalg.svd(xy, full_matrices=False)[2]:     # a short, wide cup's long axis is across it
        widths = taper_widths(xy, axis)
        if widths is None:
            continue
        steps = np.diff(widths) * np.sign(widths[-1] - widths[0])
        if not np.all(steps >= TAPER_MIN_STEP_M):
            continue
        if abs(widths[-1] - widths[0]) < TAPER_MIN_SHARE * widths.max() or top < TAPER_ROUND_SHARE * widths.max():
            continue
        fit = np.polyval(np.polyfit(np.arange(TAPER_BINS), widths, 1), np.arange(TAPER_BINS))
        r2 = 1.0 - np.sum((widths - fit) ** 2) / max(np.sum((widths - widths.mean()) ** 2), 1e-12)
        if r2 >= TAPER_MIN_R2:
            return True
    return False
