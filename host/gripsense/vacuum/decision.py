"""The vacuum-suitability decision of the paper (section II-A): planes, circles, priority, choice.

For up to `max_planes` planes, each found by RANSAC on the points the previous planes left:
statistical outlier removal on the inliers, a least-squares / PCA refit (normal and in-plane
axes), projection onto the plane, the 2-D convex hull, the circle at the centre of the hull's
extents (or the largest one), its diameter against suction cup x safety factor, the grasp
point as the circle's centre back in 3-D. Planes are ranked by the dot product of the tool's
approach direction (-normal) with the base z axis: smaller first, so the face whose normal
points most nearly up, where the tool pushes along gravity, comes first. The decision takes
the first suitable plane in that order; when none is suitable it reports the plane with the
largest circle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.perception.geometry import as_points, fit_plane, ransac_plane, statistical_inliers
from gripsense.vacuum import circle as circles
from gripsense.vacuum.params import VacuumParams

BASE_Z = np.array([0.0, 0.0, 1.0])


@dataclass
class PlaneCandidate:
    """One planar face of the object and what the vacuum check found on it (base frame, metres)."""

    normal: np.ndarray            # unit, pointing out of the object
    grasp_point: np.ndarray       # the circle's centre on the plane
    diameter_m: float             # the circle that decides (after the support limit, if enabled)
    hull_diameter_m: float        # the circle allowed by the convex hull alone (the paper's)
    support_diameter_m: float | None
    priority: float               # dot(approach, base z): smaller is better
    inliers: int
    suitable: bool
    reasons: list[str]
    R_base_tool: np.ndarray       # tool frame: z = approach (-normal), x = the face's major axis
    com_offset_m: float
    clear: bool | None
    # For plots: the face's points and hull in 3-D, and the circle in the plane.
    points: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    hull_points: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    axes: np.ndarray = field(repr=False, default_factory=lambda: np.eye(3))
    circle_radius_m: float = 0.0

    def to_dict(self) -> dict:
        return {"suitable": self.suitable, "diameter_m": round(self.diameter_m, 5),
                "grasp_point": [round(float(v), 5) for v in self.grasp_point],
                "normal": [round(float(v), 5) for v in self.normal],
                "approach": [round(float(v), 5) for v in -self.normal],
                "orientation_xyzw": [round(float(v), 6) for v in Rotation.from_matrix(self.R_base_tool).as_quat()],
                "priority": round(self.priority, 5), "inliers": self.inliers,
                "hull_diameter_m": round(self.hull_diameter_m, 5),
                "support_diameter_m": None if self.support_diameter_m is None else round(self.support_diameter_m, 5),
                "com_offset_m": round(self.com_offset_m, 5), "clear": self.clear, "reasons": self.reasons}


@dataclass
class VacuumDecision:
    """Vacuum or not, and where: the chosen plane's values and every candidate, ranked."""

    suitable: bool
    diameter_m: float
    grasp_point: np.ndarray | None
    normal: np.ndarray | None
    planes: list[PlaneCandidate]
    threshold_m: float
    reason: str
    points: int = 0
    chosen: int | None = None      # index into planes

    def to_dict(self) -> dict:
        return {"suitable": self.suitable, "diameter_m": round(self.diameter_m, 5),
                "grasp_point": None if self.grasp_point is None else [round(float(v), 5) for v in self.grasp_point],
                "normal": None if self.normal is None else [round(float(v), 5) for v in self.normal],
                "threshold_m": round(self.threshold_m, 5), "reason": self.reason, "points": self.points,
                "chosen_plane": self.chosen, "planes": [p.to_dict() for p in self.planes]}

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)


def _outward(normal: np.ndarray, face_centroid: np.ndarray, cloud_centroid: np.ndarray,
             viewpoint: np.ndarray | None) -> np.ndarray:
    """Flip the normal to point out of the object: towards the camera when known, else up, else away."""
    if viewpoint is not None:
        sign = np.sign(normal @ (viewpoint - face_centroid))
    elif abs(normal[2]) > 0.1:
        sign = np.sign(normal[2])   # the camera looked from above, so a face it saw faces up
    else:
        sign = np.sign(normal @ (face_centroid - cloud_centroid))
    return normal * (sign if sign != 0 else 1.0)


def _blocked(cloud: np.ndarray, face_mask: np.ndarray, point: np.ndarray, normal: np.ndarray,
             params: VacuumParams) -> bool:
    """Whether other parts of the object stand within the tool's radius above the suction point."""
    rel = cloud[~face_mask] - point
    height = rel @ normal
    lateral = np.linalg.norm(rel - height[:, None] * normal, axis=1)
    return bool(np.any((height > params.clearance_tolerance_m) & (lateral < params.tool_radius_m)))


def _analyse(face: np.ndarray, cloud: np.ndarray, face_mask: np.ndarray, cloud_centroid: np.ndarray,
             params: VacuumParams, viewpoint: np.ndarray | None, com: np.ndarray) -> PlaneCandidate | None:
    keep = statistical_inliers(face, params.outlier_neighbours, params.outlier_std_ratio)
    face = face[keep]
    if len(face) < max(3, params.min_plane_points // 2):
        return None
    normal, _, centroid, axes = fit_plane(face)
    normal = _outward(normal, centroid, cloud_centroid, viewpoint)
    u = axes[0]
    v = np.cross(normal, u)
    q = (face - centroid) @ np.stack([u, v], axis=1)
    hull = circles.hull_of(q)
    reasons: list[str] = []
    if hull is None:
        centre2d, hull_r = np.zeros(2), 0.0
    elif params.circle == "largest":
        centre2d, hull_r = circles.largest_in_hull(hull)
    else:
        centre2d = circles.extents_centre(hull)
        hull_r = circles.radius_in_hull(hull, centre2d)
    r, support_d = hull_r, None
    if params.require_support and hull is not None:
        grid = circles.SupportGrid(q, params.support_cell_m, hull.volume)
        if params.circle == "largest":
            centre2d, r = grid.largest(hull)
        else:
            r = min(hull_r, grid.radius_at(centre2d))
        support_d = 2 * r
    grasp = centroid + centre2d[0] * u + centre2d[1] * v
    diameter = 2 * r
    if diameter < params.threshold_m:
        reasons.append(f"circle {diameter * 100:.2f} cm < {params.threshold_m * 100:.2f} cm")
    clear = None
    if params.check_clearance:
        clear = not _blocked(cloud, face_mask, grasp, normal, params)
        if not clear:
            reasons.append(f"object parts within {params.tool_radius_m * 100:.1f} cm above the suction point")
    rel = com - grasp
    com_offset = float(np.linalg.norm(rel - (rel @ normal) * normal))
    if params.check_com and com_offset > params.max_com_offset_m:
        reasons.append(f"suction point {com_offset * 100:.1f} cm from the centre of mass")
    approach = -normal
    R = np.stack([u, np.cross(approach, u), approach], axis=1)
    hull_pts = (centroid + q[hull.vertices] @ np.stack([u, v])) if hull is not None else np.zeros((0, 3))
    return PlaneCandidate(normal=normal, grasp_point=grasp, diameter_m=diameter, hull_diameter_m=2 * hull_r,
                          support_diameter_m=support_d, priority=float(approach @ BASE_Z), inliers=len(face),
                          suitable=not reasons, reasons=reasons, R_base_tool=R, com_offset_m=com_offset,
                          clear=clear, points=face, hull_points=hull_pts, axes=np.stack([u, v, normal]),
                          circle_radius_m=r)


def check(points_base, params: VacuumParams = VacuumParams(), viewpoint=None, com=None) -> VacuumDecision:
    """Decide whether the object whose base-frame cloud is `points_base` (N,3 m) can be picked by vacuum.

    `viewpoint` (the camera position, base frame) orients normals towards it; `com` overrides
    the centre-of-mass estimate (the centroid of the cloud) used by the optional CoM check.
    """
    cloud = as_points(points_base, "object point cloud")
    threshold = params.threshold_m
    if len(cloud) < params.min_plane_points:
        return VacuumDecision(False, 0.0, None, None, [], threshold,
                              f"no object found: {len(cloud)} valid points, fewer than {params.min_plane_points}",
                              points=len(cloud))
    viewpoint = None if viewpoint is None else np.asarray(viewpoint, dtype=float)
    cloud_centroid = cloud.mean(axis=0)
    com = cloud_centroid if com is None else np.asarray(com, dtype=float)
    rng = np.random.default_rng(params.seed)
    total = len(cloud)
    if params.max_points is not None and total > params.max_points:
        cloud = cloud[np.sort(rng.choice(total, params.max_points, replace=False))]
    remaining = np.arange(len(cloud))
    planes: list[PlaneCandidate] = []
    for _ in range(params.max_planes):
        if len(remaining) < params.min_plane_points:
            break
        plane = ransac_plane(cloud[remaining], params.ransac_distance_m, rng, params.ransac_confidence,
                             params.ransac_max_iterations)
        if plane is None or len(plane.inliers) < params.min_plane_points:
            break
        face_mask = np.zeros(len(cloud), dtype=bool)
        face_mask[remaining[plane.inliers]] = True
        candidate = _analyse(cloud[face_mask], cloud, face_mask, cloud_centroid, params, viewpoint, com)
        if candidate is not None:
            planes.append(candidate)
        remaining = np.setdiff1d(remaining, remaining[plane.inliers], assume_unique=True)
    planes.sort(key=lambda p: p.priority)
    if not planes:
        return VacuumDecision(False, 0.0, None, None, [], threshold,
                              f"no plane of at least {params.min_plane_points} points found", points=total)
    chosen = next((i for i, p in enumerate(planes) if p.suitable), None)
    if chosen is None:
        # Report the best the object offers: the largest circle, the higher priority on a tie.
        index = max(range(len(planes)), key=lambda i: (planes[i].diameter_m, -i))
        best = planes[index]
        return VacuumDecision(False, best.diameter_m, best.grasp_point, best.normal, planes, threshold,
                              f"no suitable plane: plane {index + 1}: " + "; ".join(best.reasons),
                              points=total, chosen=index)
    p = planes[chosen]
    return VacuumDecision(True, p.diameter_m, p.grasp_point, p.normal, planes, threshold,
                          f"plane {chosen + 1} of {len(planes)}: circle {p.diameter_m * 100:.2f} cm", points=total,
                          chosen=chosen)
