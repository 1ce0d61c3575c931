"""Point-cloud geometry shared by the segmenter and the vacuum check: RANSAC planes, outliers.

`ransac_plane` is the vectorised RANSAC of Fischler and Bolles with adaptive stopping (the
hypothesis count needed for `confidence`, recomputed from the best inlier ratio so far, as
Open3D's `segment_plane` does) and a least-squares refit to the inliers, which is what
makes the normal accurate. `statistical_inliers` is the neighbour-distance filter PCL and
Open3D call statistical outlier removal; its neighbours come from `nearest_neighbours`, an exact
k-nearest-neighbour search on OpenCV's single k-d tree (FLANN's KDTreeSingleIndex, the index
nanoflann grew from, searched with unlimited checks), which is 1.3-1.7x faster here than SciPy's
cKDTree for the 20 neighbours of every point of a 20,000-point cloud.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from gripsense.errors import InputError


@dataclass
class Plane:
    """n·p + d = 0 with unit normal n; `inliers` indexes the points it was fitted to."""

    normal: np.ndarray
    offset: float
    inliers: np.ndarray
    iterations: int = 0

    def distance(self, points: np.ndarray) -> np.ndarray:
        return np.abs(points @ self.normal + self.offset)


def as_points(points, what: str = "point cloud") -> np.ndarray:
    """(N,3) float64 with non-finite rows dropped; InputError for any other shape."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.issubdtype(arr.dtype, np.number):
        raise InputError(f"{what} has shape {arr.shape} {arr.dtype}: expected an (N, 3) array of metres")
    arr = arr.astype(float, copy=False)
    return arr[np.all(np.isfinite(arr), axis=1)]


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Least-squares plane through `points`: (normal, offset, centroid, axes by decreasing variance)."""
    centroid = points.mean(axis=0)
    # PCA: the eigenvectors of the 3x3 scatter matrix (the same axes as an SVD of the
    # centred points, at a fraction of the cost for tens of thousands of points).
    centred = points - centroid
    _, vecs = np.linalg.eigh(centred.T @ centred)
    axes = vecs[:, ::-1].T      # rows by decreasing variance; the last is the normal
    normal = axes[2]
    return normal, float(-normal @ centroid), centroid, axes


def ransac_plane(points: np.ndarray, distance_m: float, rng: np.random.Generator | int = 0,
                 confidence: float = 0.99999999, max_iterations: int = 1000, batch: int = 16,
                 refit: bool = True, adaptive: bool = True, up: np.ndarray | None = None,
                 max_tilt_rad: float | None = None) -> Plane | None:
    """The plane with most points within `distance_m`, or None when there are fewer than 3 points.

    adaptive=False runs all `max_iterations` hypotheses (for comparisons with fixed-count RANSAC).
    With `up` and `max_tilt_rad`, only planes whose normal lies within that angle of `up` (either
    sign) are hypotheses: the search looks for the faces a tool can use and spends nothing on sides.
    """
    n = len(points)
    if n < 3:
        return None
    if distance_m <= 0:
        raise InputError(f"RANSAC distance threshold {distance_m} m is invalid: give a positive distance in metres")
    if not 0 < confidence < 1:
        raise InputError(f"RANSAC confidence {confidence} is invalid: give a probability between 0 and 1")
    rng = np.random.default_rng(rng)
    origin = points.mean(axis=0)
    P = (points - origin).astype(np.float32)   # centred float32: accurate enough and twice as fast
    X, Y, Z = (np.ascontiguousarray(P[:, i]) for i in range(3))
    thr = np.float32(distance_m)
    min_cos = None if up is None or max_tilt_rad is None else float(np.cos(max_tilt_rad))
    up_axis = None if up is None else np.asarray(up, dtype=float) / np.linalg.norm(up)
    best_count, best_normal, best_d = 0, None, 0.0
    needed, done = max_iterations, 0
    while done < min(needed, max_iterations):
        # Hypotheses are drawn in batches (vectorised normals) and scored one by one: a
        # three-term axpy per hypothesis beats a (N,3)x(3,B) matrix product, whose BLAS
        # kernel is slow for an inner dimension of 3.
        b = min(batch, max_iterations - done)
        idx = rng.integers(0, n, (b, 3))
        p0, p1, p2 = P[idx[:, 0]], P[idx[:, 1]], P[idx[:, 2]]
        normals = np.cross(p1 - p0, p2 - p0)
        norms = np.linalg.norm(normals, axis=1)
        for k in range(b):
            done += 1
            if norms[k] < 1e-12:
                continue        # collinear or repeated sample
            nx, ny, nz = normals[k] / norms[k]
            if min_cos is not None and abs(nx * up_axis[0] + ny * up_axis[1] + nz * up_axis[2]) < min_cos:
                continue        # a side, not a face the tool can use
            d = -(nx * p0[k, 0] + ny * p0[k, 1] + nz * p0[k, 2])
            count = int(np.count_nonzero(np.abs(nx * X + ny * Y + nz * Z + d) < thr))
            if count > best_count:
                best_count, best_normal, best_d = count, np.array([nx, ny, nz], dtype=float), float(d)
                w = best_count / n
                if adaptive:
                    needed = 0 if w >= 1 else int(np.ceil(np.log(1 - confidence) / np.log(max(1e-12, 1 - w ** 3))))
            if done >= needed:
                break
    if best_normal is None:
        return None
    normal, d = best_normal, best_d
    inliers = np.nonzero(np.abs(P @ normal.astype(np.float32) + np.float32(d)) < thr)[0]
    if refit and len(inliers) >= 3:
        # Least squares on the inliers, then the inliers of the refined plane: the normal of a
        # three-point hypothesis carries the noise of three points, the refit that of thousands.
        for _ in range(2):
            normal, d, _, _ = fit_plane(P[inliers].astype(float))
            inliers = np.nonzero(np.abs(P @ normal.astype(np.float32) + np.float32(d)) < thr)[0]
            if len(inliers) < 3:
                break
    return Plane(normal, float(d - normal @ origin), inliers, iterations=done)


_FLANN_KDTREE_SINGLE = 4      # cv2.flann algorithm id of KDTreeSingleIndex (exact with unlimited checks)
_FLANN_UNLIMITED_CHECKS = -1
_FLANN_LEAF_SIZE = 16         # points per leaf: 10-32 all within 5 % here
_MIN_POINTS_PER_THREAD = 4000 # below this a second thread costs more than it saves
_SEARCH_THREADS = min(4, os.cpu_count() or 1)


@lru_cache(maxsize=1)
def _search_pool() -> ThreadPoolExecutor:
    """Threads for the k-d tree queries: OpenCV releases the GIL while it searches."""
    return ThreadPoolExecutor(max_workers=_SEARCH_THREADS, thread_name_prefix="knn")


def nearest_neighbours(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(distances, indices), each (N, k), of every point's k nearest points, itself included (distance 0).

    Exact: the search visits every leaf that could hold a nearer point. Coordinates are centred
    before the float32 search, so distances carry about 1e-8 m of rounding on a 10 cm cloud.
    """
    import cv2

    pts = np.asarray(points, dtype=np.float64)
    k = min(int(k), len(pts))
    if k < 1 or len(pts) == 0:
        return np.zeros((len(pts), 0)), np.zeros((len(pts), 0), dtype=np.int64)
    centred = np.ascontiguousarray(pts - pts.mean(axis=0), dtype=np.float32)
    index = cv2.flann.Index(centred, {"algorithm": _FLANN_KDTREE_SINGLE, "leaf_max_size": _FLANN_LEAF_SIZE})
    parts = max(1, min(_SEARCH_THREADS, len(centred) // _MIN_POINTS_PER_THREAD))
    chunks = np.array_split(centred, parts)
    found = list(_search_pool().map(lambda q: index.knnSearch(q, k, params={"checks": _FLANN_UNLIMITED_CHECKS}), chunks))
    idx = np.concatenate([f[0] for f in found])
    d2 = np.concatenate([f[1] for f in found])
    return np.sqrt(np.maximum(d2.astype(np.float64), 0.0)), idx.astype(np.int64)


def statistical_inliers(points: np.ndarray, neighbours: int = 20, std_ratio: float = 2.0,
                        spacing: list | None = None) -> np.ndarray:
    """Boolean mask of points whose mean distance to their `neighbours` nearest is below
    mean + std_ratio * std of all such means.

    Counted exactly as Open3D's remove_statistical_outlier counts (so both keep the same
    points): the point itself is one of its `neighbours` (distance 0), the spread is the
    sample standard deviation, and a point whose neighbours all coincide with it is dropped.
    A list given as `spacing` receives the median distance from a point to its nearest other
    point (the cloud's sampling), which the search measured anyway.
    """
    n = len(points)
    if neighbours < 1:
        raise InputError(f"outlier neighbour count {neighbours} is invalid: give at least 1")
    if n <= neighbours:
        return np.ones(n, dtype=bool)
    dist, _ = nearest_neighbours(points, neighbours)
    if spacing is not None and dist.shape[1] > 1:
        spacing.append(float(np.median(dist[:, 1])))
    mean = dist.mean(axis=1)
    valid = mean > 0
    mu = mean[valid].mean()
    sd = mean[valid].std(ddof=1) if valid.sum() > 1 else 0.0
    return valid & (mean < mu + std_ratio * sd)
