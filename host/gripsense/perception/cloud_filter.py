"""One clean-up of an object's cloud before both decisions: the table a mask spilled onto, stray points, specks.

A mask from any segmenter is a little too large or too small, and a D435i reports a few wrong
depths in every frame. Both decisions (vacuum and jaw) read the same cleaned cloud, so that they
judge the same object. Three steps, each counted in `CleanCloud`:

1. the table band: points within `table_band_m` above the table (base z = `table_z_m`) and
   outside the outline of the object's higher points are the table the mask spilled onto, not
   the object. The band follows the noise the ring itself shows (3.5 robust sigma, see
   `band_for`), between 3 and 6 mm; a 2 mm-noise table ring spreads to about 7 mm and is only
   partly removed here, the outlier step takes what is left of it where it is sparse. Low points
   inside the outline stay: a plate's floor 6 mm up, enclosed by its rim, is the plate;
2. statistical outliers (20 neighbours, 2 standard deviations; Open3D's counting): isolated
   stray points (speckle, multipath) and the flying pixels along depth edges;
3. clusters: points linked through occupied `cluster_cell_m` voxels (26-neighbourhood); the
   largest cluster is the object, and other clusters stay only when they hold at least
   `min_cluster_share` of the points (a cup's floor seen through its opening), so a clump of
   stray points or a sliver of a neighbour is dropped.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import ndimage

from gripsense.errors import ConfigError
from gripsense.perception.geometry import as_points, statistical_inliers

CELL_SPACINGS = 2.5                    # cluster voxels of at least this many median point spacings


@dataclass(frozen=True)
class CloudFilterParams:
    table_z_m: float = 0.0             # the table top in the base frame (gripsense's convention)
    min_band_m: float = 0.003          # 3 sigma of a D435i's noise at 0.45 m plus its 1 mm step
    max_band_m: float = 0.006          # never more: the floor of a plate stands about 1 cm high
    ring_sigmas: float = 3.5           # band = this many robust sigma of the ring's heights
    outlier_neighbours: int = 20       # PCL's and Open3D's tutorial values
    outlier_std_ratio: float = 2.0
    cluster_cell_m: float = 0.005      # 2.5 point spacings of a 2 mm-voxel cloud: gaps of one missing
                                       # pixel row stay linked, a stray point 1 cm away does not; a
                                       # sparser cloud links at CELL_SPACINGS of its own spacing
    min_cluster_share: float = 0.05    # a second cluster this large is part of the object
    min_points: int = 30               # below this nothing is filtered (too little to judge)

    def __post_init__(self):
        for name in ("min_band_m", "max_band_m", "ring_sigmas", "outlier_std_ratio", "cluster_cell_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"cloud filter parameter {name} = {getattr(self, name)} must be positive")
        if self.min_band_m > self.max_band_m:
            raise ConfigError(f"cloud filter min_band_m {self.min_band_m} exceeds max_band_m {self.max_band_m}")
        if not 0 <= self.min_cluster_share <= 1:
            raise ConfigError(f"cloud filter min_cluster_share {self.min_cluster_share} must lie in [0, 1]")


@dataclass
class CleanCloud:
    """The cleaned cloud and what each step removed."""

    points: np.ndarray                 # (N, 3) base frame, metres
    kept: np.ndarray                   # (M,) bool over the input's finite points
    table_band_m: float
    removed_table: int
    removed_outliers: int
    removed_clusters: int

    def summary(self) -> dict:
        d = asdict(self)
        del d["points"], d["kept"]
        d["points"] = len(self.points)
        d["table_band_m"] = round(self.table_band_m, 5)
        return d


def band_for(heights_m: np.ndarray, params: CloudFilterParams = CloudFilterParams()) -> float:
    """The table band for a cloud whose heights above the table are `heights_m`.

    The ring a mask spills onto is table seen at the object's distance: its spread is the
    camera's noise there. Its robust sigma (1.4826 x median absolute height of the points
    within 1 cm of the table) sets the band, so a noisier camera removes a thicker ring.
    """
    near = np.abs(heights_m[np.abs(heights_m) < 0.01])
    if len(near) < 50:
        return params.min_band_m
    sigma = 1.4826 * float(np.median(near))
    return float(np.clip(params.ring_sigmas * sigma, params.min_band_m, params.max_band_m))


def _inside_outline(outline_xy: np.ndarray, xy: np.ndarray, cell_m: float) -> np.ndarray:
    """Which of the points `xy` lie inside the filled outline of `outline_xy` (seen from above),
    one cell in from its edge: the table ring lies outside an object, a plate's floor inside."""
    origin = outline_xy.min(axis=0) - 2 * cell_m
    ij = np.floor((outline_xy - origin) / cell_m).astype(np.int64)
    shape = ij.max(axis=0) + 3
    if np.prod(shape) > 10_000_000:
        return np.zeros(len(xy), dtype=bool)
    grid = np.zeros(shape, dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_erosion(ndimage.binary_fill_holes(ndimage.binary_closing(grid)))
    kl = np.floor((xy - origin) / cell_m).astype(np.int64)
    ok = np.all((kl >= 0) & (kl < shape), axis=1)
    out = np.zeros(len(xy), dtype=bool)
    out[ok] = grid[kl[ok, 0], kl[ok, 1]]
    return out


def _clusters(points: np.ndarray, cell_m: float) -> np.ndarray:
    """Cluster label of each point (0, 1, ... by decreasing size): voxels linked by 26-neighbourhood."""
    keys = np.floor((points - points.min(axis=0)) / cell_m).astype(np.int64)
    shape = keys.max(axis=0) + 1
    if np.prod(shape) > 50_000_000:      # a cloud metres across: no grid; treat it as one cluster
        return np.zeros(len(points), dtype=np.int64)
    grid = np.zeros(shape, dtype=bool)
    grid[keys[:, 0], keys[:, 1], keys[:, 2]] = True
    labels, count = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    point_labels = labels[keys[:, 0], keys[:, 1], keys[:, 2]] - 1
    sizes = np.bincount(point_labels, minlength=count)
    rank = np.empty(count, dtype=np.int64)
    rank[np.argsort(-sizes, kind="stable")] = np.arange(count)
    return rank[point_labels]


def clean_object_cloud(points, params: CloudFilterParams = CloudFilterParams()) -> CleanCloud:
    """The object's cloud (N,3 m, base frame) without the table ring, stray points and specks."""
    cloud = as_points(points, "object point cloud")
    n = len(cloud)
    kept = np.ones(n, dtype=bool)
    if n < params.min_points:
        return CleanCloud(cloud, kept, params.min_band_m, 0, 0, 0)
    heights = cloud[:, 2] - params.table_z_m
    band = band_for(heights, params)
    low = heights <= band
    if low.any() and (~low).sum() >= params.min_points:
        low &= ~_inside_outline(cloud[~low, :2], cloud[:, :2], params.cluster_cell_m)
    kept &= ~low
    removed_table = int(n - kept.sum())
    removed_outliers = removed_clusters = 0
    idx = np.nonzero(kept)[0]
    spacing: list[float] = []
    if len(idx) >= params.min_points:
        inl = statistical_inliers(cloud[idx], params.outlier_neighbours, params.outlier_std_ratio, spacing)
        removed_outliers = int((~inl).sum())
        kept[idx[~inl]] = False
        idx = idx[inl]
    if len(idx) >= params.min_points:
        # A sparse cloud (a resampled training cloud, a far object) links at its own spacing.
        cell = max(params.cluster_cell_m, CELL_SPACINGS * spacing[0]) if spacing else params.cluster_cell_m
        labels = _clusters(cloud[idx], cell)
        sizes = np.bincount(labels)
        keep_label = (sizes >= params.min_cluster_share * len(idx))
        keep_label[0] = True
        drop = ~keep_label[labels]
        removed_clusters = int(drop.sum())
        kept[idx[drop]] = False
    return CleanCloud(cloud[kept], kept, band, removed_table, removed_outliers, removed_clusters)
