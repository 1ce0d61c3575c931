"""Ray intersection with the surfaces the five catalogue objects are made of (object frame, metres).

Each object is a handful of analytic surfaces (sphere, cone/cylinder side, flat disc or
annulus, box) in its local frame: origin at the centre of its base on the table, z up. The
renderer casts one ray per pixel and keeps the nearest hit, so the synthetic camera sees
exactly the geometry a real D435i would, including the inside of the open paper cup.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


# What the catalogue leaves out but a camera sees. A 500 mL PET bottle narrows at the shoulder
# to a PCO-28 neck whose cap is about 30 mm across; a paper cup has a rolled lip and a bottom
# recessed about 10 mm above the table. Without these the bottle would show a flat 64 mm top
# that no real bottle has.
BOTTLE_CAP_RADIUS_M = 0.015
BOTTLE_NECK_HEIGHT_M = 0.025
BOTTLE_SHOULDER_HEIGHT_M = 0.04
CUP_BOTTOM_RECESS_M = 0.010
CUP_LIP_WIDTH_M = 0.0025


def surfaces(spec: ObjectSpec) -> list:
    """The analytic surfaces of `spec` in its local frame."""
    if spec.shape == "sphere":
        return [Sphere((0.0, 0.0, spec.radius_m), spec.radius_m)]
    if spec.shape == "cylinder":
        r, h = spec.radius_m, spec.height_m
        if spec.name == "bottle" and h > BOTTLE_NECK_HEIGHT_M + BOTTLE_SHOULDER_HEIGHT_M:
            body = h - BOTTLE_NECK_HEIGHT_M - BOTTLE_SHOULDER_HEIGHT_M
            rc = min(BOTTLE_CAP_RADIUS_M, r)
            return [ConeSide(r, r, 0.0, body), ConeSide(r, rc, body, body + BOTTLE_SHOULDER_HEIGHT_M),
                    ConeSide(rc, rc, body + BOTTLE_SHOULDER_HEIGHT_M, h), Disc(h, 0.0, rc)]
        return [ConeSide(r, r, 0.0, h), Disc(h, 0.0, r)]
    if spec.shape == "frustum":
        rb, rt, h = spec.bottom_radius_m, spec.radius_m, spec.height_m
        r_floor = rb + (rt - rb) * CUP_BOTTOM_RECESS_M / h
        return [ConeSide(rb, rt, 0.0, h), Disc(CUP_BOTTOM_RECESS_M, 0.0, r_floor),
                Disc(h, rt - 0.0005, rt + CUP_LIP_WIDTH_M)]
    if spec.shape == "box":
        return [Box(tuple(spec.size_m))]
    raise ValueError(f"no renderer for shape {spec.shape!r}")


def bounding_radius(spec: ObjectSpec) -> tuple[float, float]:
    """(centre height, radius) of a sphere enclosing the object, for cheap ray culling."""
    h = spec.top_height_m
    if spec.shape == "box":
        r = 0.5 * float(np.linalg.norm(spec.size_m))
    else:
        r = float(np.hypot(max(spec.radius_m, spec.bottom_radius_m) + CUP_LIP_WIDTH_M, h / 2))
    return h / 2, r


def intersect(spec: ObjectSpec, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit distance (inf for none) and unit normal of each ray against the object."""
    t = np.full(len(d), np.inf)
    n = np.zeros_like(d)
    for surface in surfaces(spec):
        ts, ns = surface.intersect(o, d)
        closer = ts < t
        t = np.where(closer, ts, t)
        n[closer] = ns[closer]
    return t, n
