"""Ray intersection with the analytic surfaces objects are made of, and their closed-form geometry (object frame, metres).

Each object is a handful of analytic surfaces (sphere, cone/cylinder side, flat disc or
annulus, box, convex prism) in its local frame: origin at the centre of its base, z up (the
axis of a bottle, cup or plate; a box's height). The renderer casts one ray per pixel and keeps
the nearest hit, so the synthetic camera sees exactly the geometry a real D435i would,
including the inside of an open cup and the recessed floor of an inverted one.

Shapes (`ObjectSpec.shape`): the catalogue's sphere, cylinder (the catalogue bottle, by name,
gets a neck), frustum (an open cup), box; and bottle (body, shoulder, neck and cap, from its
own parameters), prism (a regular n-gon prism), plate (a shallow dish: flat centre, sloped
rim). `placed_geometry(spec, T_base_object)` gives the facts a grasp label needs (top height,
footprint, body axes and extents); `rest_transform` puts any rest pose on the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.errors import InputError
from gripsense.objects import ObjectSpec

_EPS = 1e-9


@dataclass(frozen=True)
class Sphere:
    centre: tuple[float, float, float]
    radius: float

    def intersect(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        oc = o - np.asarray(self.centre)
        b = d @ oc
        c = oc @ oc - self.radius ** 2
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        t = np.where(-b - root > _EPS, -b - root, -b + root)
        t = np.where((disc >= 0) & (t > _EPS), t, np.inf)
        n = o + t[:, None] * d - np.asarray(self.centre)
        return t, n / self.radius


@dataclass(frozen=True)
class ConeSide:
    """The side of a cone frustum (a cylinder when both radii agree) between two heights; open ends."""

    r_low: float
    r_high: float
    z_low: float
    z_high: float

    def intersect(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = (self.r_high - self.r_low) / (self.z_high - self.z_low)
        a = self.r_low - k * self.z_low
        ro = a + k * o[2]
        A = d[:, 0] ** 2 + d[:, 1] ** 2 - (k * d[:, 2]) ** 2
        B = 2.0 * (o[0] * d[:, 0] + o[1] * d[:, 1] - ro * k * d[:, 2])
        C = o[0] ** 2 + o[1] ** 2 - ro ** 2
        disc = B * B - 4 * A * C
        root = np.sqrt(np.maximum(disc, 0.0))
        safe_a = np.where(np.abs(A) < 1e-12, 1e-12, A)
        t1, t2 = (-B - root) / (2 * safe_a), (-B + root) / (2 * safe_a)
        t_lo, t_hi = np.minimum(t1, t2), np.maximum(t1, t2)
        t = np.full(len(d), np.inf)
        for cand in (t_hi, t_lo):   # the nearer valid root wins, so test it last
            z = o[2] + cand * d[:, 2]
            ok = (disc >= 0) & (cand > _EPS) & (z >= self.z_low) & (z <= self.z_high) & (a + k * z >= 0)
            t = np.where(ok, cand, t)
        p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
        n = np.stack([p[:, 0], p[:, 1], -(a + k * p[:, 2]) * k], axis=1)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), _EPS)
        return t, n


@dataclass(frozen=True)
class Disc:
    """A horizontal disc or annulus at height z (inner radius r_in, outer r_out)."""

    z: float
    r_in: float
    r_out: float

    def intersect(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dz = np.where(np.abs(d[:, 2]) < 1e-12, 1e-12, d[:, 2])
        t = (self.z - o[2]) / dz
        x, y = o[0] + t * d[:, 0], o[1] + t * d[:, 1]
        r2 = x * x + y * y
        t = np.where((t > _EPS) & (r2 <= self.r_out ** 2) & (r2 >= self.r_in ** 2), t, np.inf)
        n = np.zeros_like(d)
        n[:, 2] = 1.0
        return t, n


@dataclass(frozen=True)
class Box:
    """An axis-aligned box standing on z = 0, centred on the z axis."""

    size: tuple[float, float, float]

    def intersect(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([-self.size[0] / 2, -self.size[1] / 2, 0.0])
        hi = np.array([self.size[0] / 2, self.size[1] / 2, self.size[2]])
        safe = np.where(np.abs(d) < 1e-12, 1e-12, d)
        ta, tb = (lo - o) / safe, (hi - o) / safe
        tmin, tmax = np.minimum(ta, tb), np.maximum(ta, tb)
        t_near, axis = tmin.max(axis=1), tmin.argmax(axis=1)
        t_far = tmax.min(axis=1)
        t = np.where((t_near <= t_far) & (t_near > _EPS), t_near, np.inf)
        n = np.zeros_like(d)
        n[np.arange(len(d)), axis] = -np.sign(safe[np.arange(len(d)), axis])
        return t, n


@dataclass(frozen=True)
class ConvexPrism:
    """A vertical prism over a convex polygon (vertices counter-clockwise in x, y) between two heights."""

    vertices: tuple[tuple[float, float], ...]
    z_low: float
    z_high: float

    def intersect(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = np.asarray(self.vertices, dtype=float)
        edge = np.roll(v, -1, axis=0) - v
        normals = np.stack([edge[:, 1], -edge[:, 0], np.zeros(len(v))], axis=1)   # outward for ccw
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        offsets = np.einsum("ij,ij->i", normals[:, :2], v)
        normals = np.vstack([normals, [[0, 0, 1.0], [0, 0, -1.0]]])
        offsets = np.concatenate([offsets, [self.z_high, -self.z_low]])
        # Cyrus-Beck: the ray is inside every half-space n.x <= c between t_enter and t_exit.
        denom = d @ normals.T                                  # (N, planes)
        num = offsets[None, :] - o @ normals.T                 # > 0: origin inside that half-space
        safe = np.where(np.abs(denom) < 1e-12, 1e-12, denom)
        t_plane = num / safe
        entering = denom < -1e-12
        leaving = denom > 1e-12
        t_enter = np.where(entering, t_plane, -np.inf).max(axis=1)
        t_exit = np.where(leaving, t_plane, np.inf).min(axis=1)
        parallel_out = ((np.abs(denom) <= 1e-12) & (num < 0)).any(axis=1)   # parallel to a face, outside it
        face = np.where(entering, t_plane, -np.inf).argmax(axis=1)
        t = np.where((t_enter <= t_exit) & (t_enter > _EPS) & ~parallel_out, t_enter, np.inf)
        return t, normals[face]


# What the catalogue leaves out but a camera sees. A 500 mL PET bottle narrows at the shoulder
# to a PCO-28 neck whose cap is about 30 mm across; a paper cup has a rolled lip and a bottom
# recessed about 10 mm above the table. Without these the bottle would show a flat 64 mm top
# that no real bottle has.
BOTTLE_CAP_RADIUS_M = 0.015
BOTTLE_NECK_HEIGHT_M = 0.025
BOTTLE_SHOULDER_HEIGHT_M = 0.04
CUP_BOTTOM_RECESS_M = 0.010
CUP_LIP_WIDTH_M = 0.0025
PLATE_WALL_M = 0.003             # assumption: a ceramic or melamine plate's wall is about 3 mm thick

# The rest poses each shape can take on a table (`Placement.rest`), besides a tilt on an edge.
RESTS: dict[str, tuple[str, ...]] = {
    "sphere": ("upright",),
    "box": ("upright", "lying"),
    "prism": ("upright", "lying"),
    "cylinder": ("upright", "lying"),
    "bottle": ("upright", "lying"),
    "frustum": ("upright", "inverted", "lying"),
    "plate": ("upright", "inverted"),
}


def _catalogue_bottle(spec: ObjectSpec) -> bool:
    return spec.shape == "cylinder" and spec.name == "bottle" and \
        spec.height_m > BOTTLE_NECK_HEIGHT_M + BOTTLE_SHOULDER_HEIGHT_M


def bottle_profile(spec: ObjectSpec) -> tuple[float, float, float, float]:
    """(body radius, body height, shoulder top height, cap radius) of a bottle-shaped spec."""
    r, h = spec.radius_m, spec.height_m
    if spec.shape == "bottle":
        rc = min(spec.neck_radius_m, r)
        body = h - spec.neck_height_m - spec.shoulder_height_m
        return r, body, body + spec.shoulder_height_m, rc
    rc = min(BOTTLE_CAP_RADIUS_M, r)
    body = h - BOTTLE_NECK_HEIGHT_M - BOTTLE_SHOULDER_HEIGHT_M
    return r, body, body + BOTTLE_SHOULDER_HEIGHT_M, rc


def prism_vertices(spec: ObjectSpec) -> np.ndarray:
    """(n, 2) vertices of a prism's regular n-gon (circumradius radius_m, first vertex on +x), ccw."""
    if spec.sides < 3:
        raise InputError(f"prism {spec.name!r} has {spec.sides} sides: give sides >= 3")
    a = 2 * np.pi * np.arange(spec.sides) / spec.sides
    return spec.radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)


def surfaces(spec: ObjectSpec, closed: bool = False) -> list:
    """The analytic surfaces of `spec` in its local frame.

    `closed` adds the discs that close a cylinder's or bottle's base, which only a placement
    that is not upright can show (an upright object stands on them).
    """
    if spec.shape == "sphere":
        return [Sphere((0.0, 0.0, spec.radius_m), spec.radius_m)]
    base = [Disc(0.0, 0.0, spec.radius_m)] if closed else []
    if spec.shape == "bottle" or _catalogue_bottle(spec):
        r, body, shoulder, rc = bottle_profile(spec)
        return [ConeSide(r, r, 0.0, body), ConeSide(r, rc, body, shoulder),
                ConeSide(rc, rc, shoulder, spec.height_m), Disc(spec.height_m, 0.0, rc)] + base
    if spec.shape == "cylinder":
        r, h = spec.radius_m, spec.height_m
        return [ConeSide(r, r, 0.0, h), Disc(h, 0.0, r)] + base
    if spec.shape == "frustum":
        # The side runs down to the table and the floor is recessed above it, so an inverted
        # cup shows its closed floor at the bottom of a 10 mm well.
        rb, rt, h = spec.bottom_radius_m, spec.radius_m, spec.height_m
        r_floor = rb + (rt - rb) * CUP_BOTTOM_RECESS_M / h
        return [ConeSide(rb, rt, 0.0, h), Disc(CUP_BOTTOM_RECESS_M, 0.0, r_floor),
                Disc(h, rt - 0.0005, rt + CUP_LIP_WIDTH_M)]
    if spec.shape == "box":
        return [Box(tuple(spec.size_m))]
    if spec.shape == "prism":
        return [ConvexPrism(tuple(map(tuple, prism_vertices(spec))), 0.0, spec.height_m)]
    if spec.shape == "plate":
        # Inner face: flat centre at the wall's thickness, then the rim sloping up to the top;
        # outer face: the underside from the foot (radius bottom_radius_m) to the rim's edge.
        r, rb, h, t = spec.radius_m, spec.bottom_radius_m, spec.height_m, PLATE_WALL_M
        return [Disc(t, 0.0, rb), ConeSide(rb, r, t, h), ConeSide(rb, r, 0.0, h - t),
                ConeSide(r, r, h - t, h), Disc(0.0, 0.0, rb)]
    raise InputError(f"no renderer for shape {spec.shape!r}: use one of {', '.join(RESTS)}")


def bounding_radius(spec: ObjectSpec) -> tuple[float, float]:
    """(centre height, radius) of a sphere enclosing the object, for cheap ray culling."""
    h = spec.top_height_m
    if spec.shape == "box":
        r = 0.5 * float(np.linalg.norm(spec.size_m))
    else:
        r = float(np.hypot(max(spec.radius_m, spec.bottom_radius_m) + CUP_LIP_WIDTH_M, h / 2))
    return h / 2, r


def intersect(spec: ObjectSpec, o: np.ndarray, d: np.ndarray, closed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit distance (inf for none) and unit normal of each ray against the object."""
    t = np.full(len(d), np.inf)
    n = np.zeros_like(d)
    for surface in surfaces(spec, closed):
        ts, ns = surface.intersect(o, d)
        closer = ts < t
        t = np.where(closer, ts, t)
        n[closer] = ns[closer]
    return t, n


# --- Closed-form geometry: what a grasp label needs to know of a placed object ---------------

_CIRCLE_SAMPLES = 720            # a circle's footprint as a 720-gon: within 1e-5 of its radius


def _hull_parts(spec: ObjectSpec) -> tuple[list[tuple[float, float]], np.ndarray, tuple | None]:
    """The object's convex hull as horizontal circles (height, radius), points (K,3) and a sphere (centre, r)."""
    if spec.shape == "sphere":
        return [], np.zeros((0, 3)), ((0.0, 0.0, spec.radius_m), spec.radius_m)
    if spec.shape == "bottle" or _catalogue_bottle(spec):
        r, body, _, rc = bottle_profile(spec)
        return [(0.0, r), (body, r), (spec.height_m, rc)], np.zeros((0, 3)), None
    if spec.shape == "cylinder":
        return [(0.0, spec.radius_m), (spec.height_m, spec.radius_m)], np.zeros((0, 3)), None
    if spec.shape == "frustum":
        return [(0.0, spec.bottom_radius_m), (spec.height_m, spec.radius_m + CUP_LIP_WIDTH_M)], np.zeros((0, 3)), None
    if spec.shape == "plate":
        return [(0.0, spec.bottom_radius_m), (spec.height_m - PLATE_WALL_M, spec.radius_m),
                (spec.height_m, spec.radius_m)], np.zeros((0, 3)), None
    if spec.shape == "box":
        sx, sy, sz = spec.size_m
        corners = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (0.0, sz)])
        return [], corners, None
    if spec.shape == "prism":
        v = prism_vertices(spec)
        corners = np.vstack([np.c_[v, np.zeros(len(v))], np.c_[v, np.full(len(v), spec.height_m)]])
        return [], corners, None
    raise InputError(f"no geometry for shape {spec.shape!r}: use one of {', '.join(RESTS)}")


def support(spec: ObjectSpec, w_local) -> float:
    """max over the object of x . w for a direction `w_local` in its local frame (the support function)."""
    w = np.asarray(w_local, dtype=float)
    circles, points, sphere = _hull_parts(spec)
    best = -np.inf
    radial = float(np.hypot(w[0], w[1]))
    for z, r in circles:
        best = max(best, z * w[2] + r * radial)
    if len(points):
        best = max(best, float((points @ w).max()))
    if sphere is not None:
        best = max(best, float(np.asarray(sphere[0]) @ w) + sphere[1] * float(np.linalg.norm(w)))
    return best


def local_extents(spec: ObjectSpec) -> np.ndarray:
    """Full sizes (m) of the object along its local x, y, z axes."""
    return np.array([support(spec, e) + support(spec, -e) for e in np.eye(3)])


def _rot(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rest_rotation(spec: ObjectSpec, rest: str) -> np.ndarray:
    """Rotation of the object's local frame for a rest pose, before its yaw and any tilt.

    upright: as it stands. inverted: upside down (180 deg about x). lying: on its side, the local
    z axis along the base x axis (a box on its local x face, a prism on a side face), raised by
    the half-angle of a frustum so that a cup lies on its slanted side.
    """
    if rest == "upright":
        return np.eye(3)
    if rest == "inverted":
        return np.diag([1.0, -1.0, -1.0])
    if rest == "lying":
        rise, turn = 0.0, 0.0
        if spec.shape == "frustum":
            rise = float(np.arctan2(spec.radius_m + CUP_LIP_WIDTH_M - spec.bottom_radius_m, spec.height_m))
        if spec.shape == "prism":
            turn = -np.pi / spec.sides          # a side face, not an edge, down: its normal onto +x first
        return _rot((0.0, 1.0, 0.0), np.pi / 2 - rise) @ _rot((0.0, 0.0, 1.0), turn)
    raise InputError(f"unknown rest pose {rest!r}: use upright, lying or inverted")


def rest_transform(spec: ObjectSpec, x_m: float, y_m: float, yaw_rad: float, rest: str = "upright",
                   tilt_rad: float = 0.0, tilt_azimuth_rad: float = 0.0) -> np.ndarray:
    """4x4 T_base_object of `spec` resting on the table (its lowest point at z = 0).

    R = Rz(yaw) @ tilt @ rest, where the tilt turns `tilt_rad` about the horizontal axis at
    `tilt_azimuth_rad` (from the yawed frame's x axis), so the object stands on an edge. (x_m,
    y_m) is where the midpoint of the object's local z extent (its centre, for an upright object
    the base centre's x, y) lies over the table.
    """
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    R = Rz @ _rot((np.cos(tilt_azimuth_rad), np.sin(tilt_azimuth_rad), 0.0), tilt_rad) @ rest_rotation(spec, rest)
    centre = np.array([0.0, 0.0, spec.top_height_m / 2])
    T = np.eye(4)
    T[:3, :3] = R
    lowest = -support(spec, R.T @ np.array([0.0, 0.0, -1.0]))
    T[:3, 3] = np.array([x_m, y_m, 0.0]) - R @ centre
    T[2, 3] = -lowest
    return T


@dataclass(frozen=True)
class PlacedGeometry:
    """Closed-form facts about an object placed in the base frame (metres), for grasp labels.

    top_height_m: highest point above the table. lowest_z_m: lowest point (0 when resting).
    footprint_xy: (K,2) convex polygon, counter-clockwise, of its vertical projection onto the
    table (circles as 720-gons). centre_m: centre of its local bounding box. axes: 3x3, columns
    the object's local x, y, z axes in the base frame (z: the axis of a bottle, cup or plate, a
    box's height). extents_m: full sizes along those axes.
    """

    top_height_m: float
    lowest_z_m: float
    footprint_xy: np.ndarray
    centre_m: np.ndarray
    axes: np.ndarray
    extents_m: np.ndarray

    @property
    def footprint_width_m(self) -> float:
        """The footprint's least width (its narrowest caliper), e.g. what a top-down jaw must span at least."""
        P = self.footprint_xy
        best = np.inf
        for k in range(len(P)):
            e = P[(k + 1) % len(P)] - P[k]
            n = np.array([-e[1], e[0]]) / (np.linalg.norm(e) or 1.0)
            proj = (P - P[k]) @ n
            best = min(best, float(proj.max() - proj.min()))
        return best


def placed_geometry(spec: ObjectSpec, T_base_object) -> PlacedGeometry:
    """Top height, footprint, body axes and extents of `spec` placed at `T_base_object`."""
    from scipy.spatial import ConvexHull

    T = np.asarray(T_base_object, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    top = p[2] + support(spec, R.T @ np.array([0.0, 0.0, 1.0]))
    low = p[2] - support(spec, R.T @ np.array([0.0, 0.0, -1.0]))
    circles, points, sphere = _hull_parts(spec)
    a = 2 * np.pi * np.arange(_CIRCLE_SAMPLES) / _CIRCLE_SAMPLES
    ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    samples = [points] + [ring * r + [0.0, 0.0, z] for z, r in circles]
    xy = np.vstack(samples) @ R.T + p if sum(len(q) for q in samples) else np.zeros((0, 3))
    if sphere is not None:
        centre = R @ np.asarray(sphere[0]) + p
        xy = np.vstack([xy, ring * sphere[1] + centre])    # a sphere's shadow is its great circle
    xy = xy[:, :2]
    hull = ConvexHull(xy)
    footprint = xy[hull.vertices]                            # scipy gives 2-D hulls counter-clockwise
    lo = np.array([-support(spec, -e) for e in np.eye(3)])
    hi = np.array([support(spec, e) for e in np.eye(3)])
    return PlacedGeometry(float(top), float(low), footprint, R @ ((lo + hi) / 2) + p, R.copy(), hi - lo)
