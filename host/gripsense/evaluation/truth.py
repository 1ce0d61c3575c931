"""Physical ground truth of the held-out objects and the criteria that judge a vacuum answer and a jaw grasp.

Everything is measured on the suite's own geometry (suite.py), never on the product's labels:
each object is ray-cast alone, in its resting frame, by parallel rays (from 1 km away, so the
rays through a 25 cm patch are parallel to 0.03 mrad) on a 0.5 mm grid, giving height maps
along a direction: from above (the top surface), from below (the underside), and along the
normal of every tilted upward face. A scene's yaw and position only move these maps. Widths
and circle diameters come out within about +-0.5 mm (one cell) of the analytic values.

Vacuum (`vacuum_suitable`):
- a face is a connected patch of the map along an upward normal n (within 25 deg of +z: the
  tool's reach in tilt, brief) that is level (each cell has neighbours at its height along both
  grid axes: a slope under 1 deg) at one height;
- the circle the cup can use is centred on a face pixel; its radius is the distance to the
  face's edge, and nothing of the object may stand more than 2 mm (CLEARANCE_TOL_M: facets and
  chamfers) above the face's plane within the tool's 3 cm radius of the centre (design notes);
- suitable when the largest such circle is at least 3.4 cm across (the paper: the 1.7 cm cup
  times 2). Within +-3 mm of 3.4 cm an object is borderline and either answer counts as right.

Jaws (`jaw_takeable`), with the team's grasp convention (TCP min(35 mm, half the height) below
the top; pads 44 mm tall, 30 mm wide, centred on the TCP):
- the jaws must straddle everything of the body above the pads' lower edge, so the width that
  must fit is the narrowest width, over horizontal closing directions, of the convex hull of
  the body's footprint above that height; takeable when it is at most 92 mm: the 100 mm
  opening less 4 mm each side for the grasp's position error and the pads' give (assumption;
  the paper's 9 cm box fits with 5 mm a side; the nearest widths above are 11 and 13.8 cm);
- narrow axes: the closing directions where that width has a local minimum within 3 % of the
  narrowest (a square's two axes, a hexagon's three across-flats directions; 3 % covers the
  0.5 mm grid); a body whose width varies by no more than 3 % over all directions is round
  and any horizontal closing axis is right.

A jaw grasp (TCP quaternion wxyz and position, base frame) is right when all of:
- approach (TCP z) within 20 deg of straight down, or of the inward normal of an upward flat
  face of at least 4 cm² (a tilted box's top);
- closing axis (TCP y, its horizontal direction) within 15 deg of a narrow axis (any, if round);
- the TCP within 10 mm, measured across the approach, of the body's centre at the TCP's height
  (clamped into the body): along the pads' width (TCP x) the centroid of the body's horizontal
  section there (a grasp off it tips the body), along the closing axis the middle of the
  section's extent within the pads' 30 mm strip (where closing jaws centre a body);
- the pads' vertical span (44 mm along the approach, 30 mm along TCP x, centred on the TCP)
  overlaps the body's height by at least min(20 mm, half the body's height);
- the TCP above the table (z > 0), and the finger tips too: they reach FINGER_TIP_BELOW_PAD_M
  past the pads' lower edge along the approach, and tips below the table top jam the jaws
  before they close (the MuJoCo world: a pen gripped with the TCP at its 10 mm top).

A suction point (the product's own pick with the cup) is right when it lies within 3 mm,
across the face, of a centre where the 3.4 cm circle fits with the tool's clearance, and
within 5 mm of that face's plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from gripsense.emulator.actuator import OPEN_GAP_M
from gripsense.emulator.physics import PAD_HEIGHT_M
from gripsense.errors import InputError
from gripsense.evaluation.suite import ObjectSpec, Placed

MAP_STEP_M = 0.0005                  # height-map grid: 0.5 mm, a sixth of the borderline band
FAR_M = 1000.0                       # parallel rays: the source 1 km away
FACE_MAX_TILT_RAD = np.radians(25.0)  # upward face: normal within 25 deg of +z (brief)
FLAT_TILT_RAD = np.radians(1.0)      # a face cell's surface within 1 deg of the face's plane (from neighbouring heights)
FACE_HEIGHT_GAP_M = 0.0005           # face pixels more than this apart in height are different faces
CLEARANCE_TOL_M = 0.002              # surface within 2 mm above the face's plane does not block the tool (assumption)
VACUUM_THRESHOLD_M = 0.034           # the paper: 1.7 cm cup x safety factor 2
TOOL_RADIUS_M = 0.03                 # design notes: vacuum tool body 6 cm across (assumption)
BORDERLINE_M = 0.003                 # brief: +-3 mm of the threshold is borderline
GRASP_DEPTH_M = 0.035                # design notes: TCP min(35 mm, half the height) below the top
PAD_WIDTH_M = 0.030                  # design notes / emulator.physics: pads 30 mm wide
JAW_SIDE_CLEARANCE_M = 0.004         # assumption: 4 mm each side for the grasp's position error and the pads' give
JAW_MAX_WIDTH_M = OPEN_GAP_M - 2 * JAW_SIDE_CLEARANCE_M   # 92 mm: the paper's 9 cm box fits, the 11 cm box does not
ROUND_RATIO = 1.03                   # width within 3 % in every direction: round
NARROW_RATIO = 1.03                  # local minima within 3 % of the narrowest are narrow axes
APPROACH_FACE_MIN_AREA_M2 = 4e-4     # a face must be 4 cm² to offer its normal as an approach
WIDTH_STEP_RAD = np.radians(0.25)
APPROACH_TOL_RAD = np.radians(20.0)  # brief
AXIS_TOL_RAD = np.radians(15.0)      # brief
FINGER_TIP_BELOW_PAD_M = 0.003   # the finger tip past the pad's lower edge (an assumption of the
                                 # gripper's build, as world.gripper.TIP_BELOW_PAD_M)
CENTRE_TOL_M = 0.010                 # brief
PAD_OVERLAP_M = 0.020                # brief: min(20 mm, half the body height)
POINT_TOL_M = 0.003                  # a suction point this close (across the face) to a valid circle centre is on it (assumption: cloud noise)
POINT_PLANE_TOL_M = 0.005            # and this close to the face's plane (assumption: 2.5 sigma of 2 mm noise)


@dataclass
class HeightMap:
    """Parallel-ray map along unit `n`: `s` = coordinate of the first hit along n (NaN: none), per grid cell.

    Cell (i, j) is the ray through origin + (j + 0.5) step e1 + (i + 0.5) step e2."""

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    n: np.ndarray
    step: float
    s: np.ndarray
    facing: np.ndarray       # |hit normal . n|

    def cell_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """(H,W) coordinates of the cell centres along e1 and e2 from the origin."""
        h, w = self.s.shape
        a = (np.arange(w) + 0.5) * self.step
        b = (np.arange(h) + 0.5) * self.step
        return np.meshgrid(a, b)


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing n to a right-handed basis (e1 along base x where possible)."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def height_map(ray_scene, n, centre, half_m: float, step: float = MAP_STEP_M) -> HeightMap:
    """Cast parallel rays along -n over a (2 half_m)² patch centred on `centre`, perpendicular to n."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    e1, e2 = _basis(n)
    cells = int(np.ceil(2 * half_m / step - 1e-9)) | 1
    # A whole, odd number of cells: the maps along +z and -z share one grid, and a cell's centre
    # sits on `centre` (a round face centred there keeps its full inscribed circle on the grid).
    half_m = cells * step / 2
    origin = np.asarray(centre, float) - half_m * (e1 + e2)
    a = (np.arange(cells) + 0.5) * step
    A, B = np.meshgrid(a, a)
    targets = origin + A.reshape(-1, 1) * e1 + B.reshape(-1, 1) * e2
    source = np.asarray(centre, float) + FAR_M * n
    d = targets - source
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    gid, dist, normal = ray_scene.cast(source, d)
    hit = gid >= 0
    pts = source + d * np.where(hit, dist, 0.0)[:, None]
    s = np.where(hit, pts @ n, np.nan).reshape(cells, cells)
    facing = np.where(hit, np.abs(normal @ n), 0.0).reshape(cells, cells)
    return HeightMap(origin, e1, e2, n, step, s, facing)


@dataclass
class Face:
    """An upward flat face of an object (resting frame)."""

    normal: np.ndarray
    height_m: float          # its plane's coordinate along the normal
    area_m2: float
    diameter_m: float        # the largest circle the cup may use on it, with the tool's clearance
    diameter_unblocked_m: float   # the same without the clearance rule (for the report)
    centre: np.ndarray       # that circle's centre (resting frame), or the face's centroid
    grid: HeightMap | None = None      # the map the face was found on
    radius: np.ndarray | None = None   # per cell of `grid`: the circle's radius there with the clearance (0 off the face)


@dataclass
class ObjectTruth:
    """Ground truth of one object in its resting frame (z up, table at z = 0)."""

    name: str
    top_z: float
    bottom_z: float
    faces: list[Face]
    vacuum_diameter_m: float
    top: HeightMap           # along +z
    bottom_z_map: np.ndarray   # (same grid) the lowest material's z per column, NaN none
    grasp_z: float           # the convention's TCP height
    width_m: float           # narrowest width to straddle above the pads' lower edge
    widths_m: np.ndarray     # per closing direction WIDTH_STEP_RAD apart, [0, pi)
    round: bool
    narrow_yaws: np.ndarray  # closing directions (rad, resting frame, in [0, pi)) that are narrow axes
    footprint: np.ndarray    # (K,2) convex hull of the whole footprint (resting frame xy, from the parts' vertices)
    footprint_centre: np.ndarray   # (2,) centre of the footprint's bounding box
    approach_dirs: list[np.ndarray] = field(default_factory=list)   # allowed approach vectors (unit, into the object)

    @property
    def height_m(self) -> float:
        return self.top_z - self.bottom_z

    @property
    def vacuum_suitable(self) -> bool:
        return self.vacuum_diameter_m >= VACUUM_THRESHOLD_M

    @property
    def vacuum_borderline(self) -> bool:
        return abs(self.vacuum_diameter_m - VACUUM_THRESHOLD_M) <= BORDERLINE_M

    @property
    def jaw_takeable(self) -> bool:
        return self.width_m <= JAW_MAX_WIDTH_M

    def support(self, theta: float) -> float:
        """How far the footprint reaches from its centre along direction theta (rad, resting frame)."""
        u = np.array([np.cos(theta), np.sin(theta)])
        return float(((self.footprint - self.footprint_centre) @ u).max())

    def centre_offset(self, yaw: float) -> np.ndarray:
        """The footprint's centre relative to the object's origin after turning it by yaw."""
        c, s = np.cos(yaw), np.sin(yaw)
        return np.array([[c, -s], [s, c]]) @ self.footprint_centre

    def section(self, z: float) -> np.ndarray:
        """(H,W) bool: grid columns where the body holds material at height z."""
        with np.errstate(invalid="ignore"):
            return (self.bottom_z_map <= z) & (self.top.s >= z)

    def to_dict(self) -> dict:
        return {"vacuum_suitable": self.vacuum_suitable, "vacuum_borderline": self.vacuum_borderline,
                "vacuum_diameter_m": round(self.vacuum_diameter_m, 5), "jaw_takeable": self.jaw_takeable,
                "jaw_width_m": round(self.width_m, 5), "round": self.round,
                "narrow_yaws_deg": [round(float(np.degrees(a)), 2) for a in self.narrow_yaws],
                "top_z_m": round(self.top_z, 5), "height_m": round(self.height_m, 5)}


def _upward_normals(spec: ObjectSpec) -> list[np.ndarray]:
    """+z and every flat-face normal of the object within 25 deg of +z after resting (deduplicated)."""
    R_rest = spec.T_rest[:3, :3]
    out = [np.array([0.0, 0.0, 1.0])]
    for part in spec.parts:
        for n in part.flat_normals() @ (R_rest @ part.T[:3, :3]).T:
            if n[2] >= np.cos(FACE_MAX_TILT_RAD) and all(n @ m < np.cos(np.radians(1.0)) for m in out):
                out.append(n / np.linalg.norm(n))
    return out


def _level(s: np.ndarray, tol: float) -> np.ndarray:
    """(H,W) bool: cells with a neighbour at the same height (within tol) along both grid axes.

    Flatness comes from the heights themselves: MuJoCo's hit normals on meshes are smoothed
    across edges, so they tilt near a face's rim although the face is flat."""
    pad = np.pad(s, 1, constant_values=np.nan)
    c = pad[1:-1, 1:-1]
    with np.errstate(invalid="ignore"):
        same = [np.abs(nb - c) <= tol for nb in (pad[1:-1, :-2], pad[1:-1, 2:], pad[:-2, 1:-1], pad[2:, 1:-1])]
    return (same[0] | same[1]) & (same[2] | same[3])


def _faces(hm: HeightMap) -> list[Face]:
    """The flat faces seen along hm.n, each with its usable circle."""
    hit = np.isfinite(hm.s)
    flat = hit & _level(hm.s, hm.step * np.tan(FLAT_TILT_RAD))
    if not flat.any():
        return []
    faces = []
    values = np.sort(hm.s[flat])
    cuts = np.flatnonzero(np.diff(values) > FACE_HEIGHT_GAP_M)
    groups = np.split(values, cuts + 1)
    A, B = hm.cell_xy()
    for g in groups:
        lo, hi = g[0] - 1e-6, g[-1] + 1e-6
        with np.errstate(invalid="ignore"):
            level = flat & (hm.s >= lo) & (hm.s <= hi)
        labels, count = ndimage.label(level, structure=np.ones((3, 3)))
        for k in range(1, count + 1):
            face = labels == k
            height = float(np.median(hm.s[face]))
            with np.errstate(invalid="ignore"):
                blocked = hit & (hm.s > height + CLEARANCE_TOL_M)
            radius = ndimage.distance_transform_edt(face) * hm.step - hm.step / 2
            clear = ndimage.distance_transform_edt(~blocked) * hm.step >= TOOL_RADIUS_M if blocked.any() \
                else np.ones_like(face)
            usable = face & clear
            d_free = 2 * float(radius[face].max())
            d = 2 * float(radius[usable].max()) if usable.any() else 0.0
            idx = np.argmax(np.where(usable, radius, -1.0)) if usable.any() else np.argmax(np.where(face, radius, -1.0))
            i, j = np.unravel_index(idx, face.shape)
            centre = hm.origin + A[i, j] * hm.e1 + B[i, j] * hm.e2 + height * hm.n - (hm.origin @ hm.n) * hm.n
            faces.append(Face(hm.n.copy(), height, float(face.sum()) * hm.step ** 2, max(d, 0.0), max(d_free, 0.0), centre,
                              hm, np.where(usable, np.maximum(radius, 0.0), 0.0).astype(np.float32)))
    return faces


def _widths(points: np.ndarray) -> np.ndarray:
    """Width of a 2-D point set along each closing direction WIDTH_STEP_RAD apart in [0, pi)."""
    theta = np.arange(0, np.pi, WIDTH_STEP_RAD)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    proj = points @ u.T
    return proj.max(axis=0) - proj.min(axis=0)


def _hull(points: np.ndarray) -> np.ndarray:
    try:
        return points[ConvexHull(points).vertices]
    except Exception:   # noqa: BLE001 - degenerate (a line of cells): every point is on the hull
        return points


def _cells_to_points(hm: HeightMap, cells: np.ndarray) -> np.ndarray:
    """The corners of the given grid cells as resting-frame xy points (the map is along +z)."""
    A, B = hm.cell_xy()
    h = hm.step / 2
    a, b = A[cells], B[cells]
    corners = np.concatenate([np.stack([a + dx, b + dy], axis=1) for dx in (-h, h) for dy in (-h, h)])
    return corners + hm.origin[:2]


def compute_truth(spec: ObjectSpec, step: float = MAP_STEP_M) -> ObjectTruth:
    """Measure `spec` alone in its resting frame (see the module docstring for every rule)."""
    from gripsense.evaluation.render import build_scene

    scene = build_scene([(spec, spec.T_rest, 0)], table=False)
    # A patch that holds the whole object and the tool's radius around any face on it.
    verts = []
    for part in spec.parts:
        Tp = spec.T_rest @ part.T
        pts = part.support_points() @ Tp[:3, :3].T + Tp[:3, 3]
        if part.kind == "sphere":   # its equator (1.3 um inside the circle at 720 points) and poles
            a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
            ring = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
            pts = Tp[:3, 3] + part.size[0] * np.vstack([ring, [[0, 0, 1.0], [0, 0, -1.0]]])
        verts.append(pts)
    verts = np.vstack(verts)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.linalg.norm(hi - lo)) + TOOL_RADIUS_M + 2 * step

    top = height_map(scene, [0, 0, 1], centre, half, step)
    if not np.isfinite(top.s).any():
        raise InputError(f"object {spec.name}: the rays hit nothing: check its parts")
    below = height_map(scene, [0, 0, -1], centre, half, step)
    # The map from below has e1 = x, e2 = -y: flip its rows onto the top map's grid.
    bottom_z = -below.s[::-1, :]
    faces = []
    for n in _upward_normals(spec):
        hm = top if n[2] > 1 - 1e-9 else height_map(scene, n, centre, half, step)
        faces += _faces(hm)
    diameter = max((f.diameter_m for f in faces), default=0.0)

    top_z = float(np.nanmax(top.s))
    bottom = float(np.nanmin(bottom_z))
    height = top_z - bottom
    grasp_z = top_z - min(GRASP_DEPTH_M, height / 2)
    pad_bottom = grasp_z - PAD_HEIGHT_M / 2
    hit = np.isfinite(top.s)
    with np.errstate(invalid="ignore"):
        shadow = hit & (top.s >= pad_bottom)
    pts = _hull(_cells_to_points(top, shadow))
    widths = _widths(pts)
    w_min = float(widths.min())
    is_round = float(widths.max()) <= ROUND_RATIO * w_min
    prev, nxt = np.roll(widths, 1), np.roll(widths, -1)
    minima = (widths <= prev) & (widths <= nxt) & (widths <= NARROW_RATIO * w_min)
    yaws = np.arange(0, np.pi, WIDTH_STEP_RAD)[minima]
    # Plateaus (a flat minimum over several steps) give neighbouring yaws: keep one per 5 deg run.
    keep = []
    for y in yaws:
        if not keep or y - keep[-1][-1] > np.radians(5.0):
            keep.append([y])
        else:
            keep[-1].append(y)
    if len(keep) > 1 and keep[0][0] < np.radians(5.0) and keep[-1][-1] > np.pi - np.radians(5.0):
        keep[0] = [y - np.pi for y in keep[-1]] + keep[0]
        keep.pop()
    narrow = np.array([np.mod(np.mean(k), np.pi) for k in keep])
    # The footprint from the geometry itself (not the grid), so touching pairs touch to the micrometre.
    footprint = _hull(verts[:, :2])
    fc = 0.5 * (footprint.min(axis=0) + footprint.max(axis=0))
    approach = [np.array([0.0, 0.0, -1.0])]
    for f in faces:
        if f.area_m2 >= APPROACH_FACE_MIN_AREA_M2 and all(-f.normal @ a < np.cos(np.radians(1.0)) for a in approach):
            approach.append(-f.normal)
    return ObjectTruth(spec.name, top_z, bottom, faces, diameter, top, bottom_z, grasp_z, w_min, widths, is_round,
                       narrow, footprint, fc, approach)


@lru_cache(maxsize=128)
def object_truth(spec: ObjectSpec) -> ObjectTruth:
    """`compute_truth`, once per object (the catalogue's specs are singletons)."""
    return compute_truth(spec)


# ---- judging a jaw grasp ------------------------------------------------------------------------

@dataclass
class JawJudgement:
    """One jaw grasp against the criteria; every error is kept for the medians."""

    right: bool
    approach_err_deg: float
    axis_err_deg: float          # 0 for round bodies
    centre_err_m: float
    pad_overlap_m: float
    tcp_z_m: float
    failures: list[str]

    def to_dict(self) -> dict:
        return {"right": self.right, "approach_err_deg": round(self.approach_err_deg, 2),
                "axis_err_deg": round(self.axis_err_deg, 2), "centre_err_mm": round(self.centre_err_m * 1000, 2),
                "pad_overlap_mm": round(self.pad_overlap_m * 1000, 2), "tcp_z_mm": round(self.tcp_z_m * 1000, 2),
                "failures": ";".join(self.failures)}


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def judge_jaw(truth: ObjectTruth, placed: Placed, quaternion_wxyz, position_m) -> JawJudgement:
    """Judge a TCP pose (base frame) on the object where `placed` puts it (see the module docstring)."""
    q = np.asarray(quaternion_wxyz, float)
    R_base_tcp = Rotation.from_quat(q[[1, 2, 3, 0]] / np.linalg.norm(q)).as_matrix()
    Rz = Rotation.from_euler("z", placed.yaw_rad).as_matrix()
    # Into the resting frame: the placement is a yaw and a shift on the table.
    R = Rz.T @ R_base_tcp
    p = Rz.T @ (np.asarray(position_m, float) - np.array([placed.x_m, placed.y_m, 0.0]))
    x_axis, y_axis, approach = R[:, 0], R[:, 1], R[:, 2]
    failures = []

    approach_err = min(_angle(approach, a) for a in truth.approach_dirs)
    if approach_err > APPROACH_TOL_RAD:
        failures.append(f"approach {np.degrees(approach_err):.0f} deg off")

    if truth.round:
        axis_err = 0.0
    else:
        yaw = np.arctan2(y_axis[1], y_axis[0])
        diff = np.abs(np.mod(yaw - truth.narrow_yaws + np.pi / 2, np.pi) - np.pi / 2)
        axis_err = float(diff.min())
        if axis_err > AXIS_TOL_RAD:
            failures.append(f"closing axis {np.degrees(axis_err):.0f} deg off the narrow axis")

    z_eval = float(np.clip(p[2], truth.bottom_z + 0.001, truth.top_z - 0.001))
    section = truth.section(z_eval)
    if not section.any():
        section = truth.section(truth.grasp_z)
    A, B = truth.top.cell_xy()
    xy = np.stack([A[section], B[section]], axis=1) + truth.top.origin[:2]
    xh = x_axis[:2] if np.linalg.norm(x_axis[:2]) > 1e-6 else np.array([-y_axis[1], y_axis[0]])
    xh = xh / np.linalg.norm(xh)
    yh = np.array([-xh[1], xh[0]])
    along_x, along_y = xy @ xh, xy @ yh
    cx = float(along_x.mean())
    strip = np.abs(along_x - cx) <= PAD_WIDTH_M / 2
    cy = 0.5 * (float(along_y[strip].min()) + float(along_y[strip].max()))
    centre = np.array([*(cx * xh + cy * yh), z_eval])
    d = p - centre
    a = approach / np.linalg.norm(approach)
    centre_err = float(np.linalg.norm(d - (d @ a) * a))
    if centre_err > CENTRE_TOL_M:
        failures.append(f"centre {centre_err * 1000:.0f} mm off")

    half_span = PAD_HEIGHT_M / 2 * abs(a[2]) + PAD_WIDTH_M / 2 * abs(x_axis[2])
    overlap = min(p[2] + half_span, truth.top_z) - max(p[2] - half_span, truth.bottom_z)
    need = min(PAD_OVERLAP_M, truth.height_m / 2)
    if overlap < need - 1e-9:
        failures.append(f"pads overlap the body by {max(overlap, 0) * 1000:.0f} mm (need {need * 1000:.0f})")
    if p[2] <= 0:
        failures.append(f"TCP {p[2] * 1000:.0f} mm below the table top")
    tips_z = p[2] - (PAD_HEIGHT_M / 2 + FINGER_TIP_BELOW_PAD_M) * abs(a[2])
    if p[2] > 0 and tips_z < 0:
        failures.append(f"finger tips {-tips_z * 1000:.0f} mm below the table top")
    return JawJudgement(not failures, float(np.degrees(approach_err)), float(np.degrees(axis_err)), centre_err,
                        float(overlap), float(p[2]), failures)


def vacuum_point_ok(truth: ObjectTruth, placed: Placed, point_m) -> bool:
    """Whether a suction point (base frame) lies where the cup's 3.4 cm circle fits with the tool's
    clearance: within POINT_TOL_M across a face of such a centre, and within POINT_PLANE_TOL_M of
    the face's plane (the measured surface is noisy). Borderline objects: the circle may be 3 mm smaller."""
    Rz = Rotation.from_euler("z", placed.yaw_rad).as_matrix()
    p = Rz.T @ (np.asarray(point_m, float) - np.array([placed.x_m, placed.y_m, 0.0]))
    need = (VACUUM_THRESHOLD_M - (BORDERLINE_M if truth.vacuum_borderline else 0.0)) / 2
    for f in truth.faces:
        if f.grid is None or f.diameter_m < 2 * need or abs(p @ f.normal - f.height_m) > POINT_PLANE_TOL_M:
            continue
        g = f.grid
        a, b = (p - g.origin) @ g.e1, (p - g.origin) @ g.e2
        r = int(np.ceil(POINT_TOL_M / g.step))
        j, i = int(np.floor(a / g.step)), int(np.floor(b / g.step))
        window = f.radius[max(i - r, 0):i + r + 1, max(j - r, 0):j + r + 1]
        if window.size and float(window.max()) >= need:
            return True
    return False


def vacuum_right(truth: ObjectTruth, suitable: bool) -> bool:
    """The product's vacuum answer against the truth; a borderline object takes either answer."""
    return truth.vacuum_borderline or bool(suitable) == truth.vacuum_suitable


def top_down_grasp(yaw_rad: float, position_m) -> tuple[np.ndarray, np.ndarray]:
    """(quaternion wxyz, position) of a straight-down TCP whose closing axis (y) points along yaw (base frame)."""
    R = np.column_stack([[-np.sin(yaw_rad), np.cos(yaw_rad), 0.0], [np.cos(yaw_rad), np.sin(yaw_rad), 0.0], [0, 0, -1.0]])   # x = y × z
    q = Rotation.from_matrix(R).as_quat()
    return np.array([q[3], q[0], q[1], q[2]]), np.asarray(position_m, float)


def true_grasp(truth: ObjectTruth, placed: Placed) -> tuple[np.ndarray, np.ndarray]:
    """The obvious right grasp: straight down, closing along the first narrow axis, at the body's centre and the convention's height."""
    yaw = float(truth.narrow_yaws[0]) if len(truth.narrow_yaws) and not truth.round else 0.0
    section = truth.section(truth.grasp_z)
    A, B = truth.top.cell_xy()
    c = np.array([A[section].mean(), B[section].mean()]) + truth.top.origin[:2]
    Rz = Rotation.from_euler("z", placed.yaw_rad).as_matrix()
    p = Rz @ np.array([c[0], c[1], truth.grasp_z]) + np.array([placed.x_m, placed.y_m, 0.0])
    return top_down_grasp(yaw + placed.yaw_rad, p)
