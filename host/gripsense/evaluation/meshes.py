"""Triangle meshes for the held-out suite's shapes: solids of revolution and prisms (no product code).

Every mesh is a closed, consistently wound (outward, counter-clockwise seen from outside)
triangle surface in its own frame, z up, the base at z = 0 where the shape stands on the
table. MuJoCo casts rays against these triangles (not their convex hull), so an open cup's
inside and floor are seen from above; tests/evaluation checks it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.errors import InputError

SEGMENTS = 48     # facets around a revolved shape: the chord error at r = 4 cm is 0.09 mm (assumption, far below 1 mm noise)


@dataclass(frozen=True)
class Mesh:
    """A closed triangle surface: vertices (V,3) metres, faces (F,3) vertex indices, outward winding."""

    vertices: np.ndarray
    faces: np.ndarray

    def flat_normals(self, min_area_m2: float = 1e-5) -> np.ndarray:
        """Unit normals of the mesh's flat faces (triangles of one normal adding up to at least
        `min_area_m2`, 10 mm² by default): where a suction cup could sit."""
        v = self.vertices[self.faces]
        cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        area = 0.5 * np.linalg.norm(cross, axis=1)
        keep = area > 1e-12
        n = cross[keep] / (2 * area[keep, None])
        a = area[keep]
        keys = np.round(n, 3)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        total = np.bincount(inv.ravel(), weights=a, minlength=len(uniq))
        out = uniq[total >= min_area_m2]
        return out / np.linalg.norm(out, axis=1, keepdims=True)


def revolve(profile_rz, segments: int = SEGMENTS) -> Mesh:
    """The solid swept by a closed (r, z) profile about the z axis.

    `profile_rz` is a polygon in the half-plane r >= 0, walked counter-clockwise in the
    (r, z) plane (outward normals point away from the material); points on the axis (r = 0)
    become poles. The polygon closes itself (last point back to the first).
    """
    prof = np.asarray(profile_rz, dtype=float)
    if prof.ndim != 2 or prof.shape[1] != 2 or len(prof) < 3 or np.any(prof[:, 0] < 0):
        raise InputError("revolve profile: expected at least three (r, z) points with r >= 0")
    # Signed area in the (r, z) plane: counter-clockwise is positive.
    area = 0.5 * np.sum(prof[:, 0] * np.roll(prof[:, 1], -1) - np.roll(prof[:, 0], -1) * prof[:, 1])
    if area <= 0:
        raise InputError("revolve profile: walk it counter-clockwise in the (r, z) plane")
    angles = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    c, s = np.cos(angles), np.sin(angles)
    verts: list[np.ndarray] = []
    rings: list[list[int] | int] = []   # per profile point: a ring of vertex ids, or one pole id
    for r, z in prof:
        if r < 1e-9:
            rings.append(len(verts))
            verts.append(np.array([0.0, 0.0, z]))
        else:
            start = len(verts)
            verts.extend(np.stack([r * c, r * s, np.full(segments, z)], axis=1))
            rings.append(list(range(start, start + segments)))
    faces = []
    for k in range(len(prof)):
        a, b = rings[k], rings[(k + 1) % len(prof)]
        for j in range(segments):
            j1 = (j + 1) % segments
            if isinstance(a, int) and isinstance(b, int):
                continue   # an edge along the axis sweeps nothing
            if isinstance(a, int):
                faces.append((a, b[j], b[j1]))
            elif isinstance(b, int):
                faces.append((a[j], b, a[j1]))
            else:
                faces.append((a[j], b[j], b[j1]))
                faces.append((a[j], b[j1], a[j1]))
    mesh = Mesh(np.asarray(verts), np.asarray(faces, dtype=np.int64))
    return _outward(mesh)


def prism(polygon_xy, height_m: float) -> Mesh:
    """A vertical prism over a convex polygon (counter-clockwise, metres), base at z = 0."""
    poly = np.asarray(polygon_xy, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3 or not height_m > 0:
        raise InputError("prism: expected at least three (x, y) points and a positive height")
    n = len(poly)
    bottom = np.column_stack([poly, np.zeros(n)])
    top = np.column_stack([poly, np.full(n, float(height_m))])
    centre_b = np.array([[*poly.mean(axis=0), 0.0]])
    centre_t = np.array([[*poly.mean(axis=0), float(height_m)]])
    verts = np.vstack([bottom, top, centre_b, centre_t])
    cb, ct = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i), (ct, n + i, n + j), (cb, j, i)]
    return _outward(Mesh(verts, np.asarray(faces, dtype=np.int64)))


def regular_polygon(sides: int, across_flats_m: float, yaw_rad: float = 0.0) -> np.ndarray:
    """(sides, 2) vertices of a regular polygon, counter-clockwise, with a flat's normal along +x at yaw 0."""
    if sides < 3 or not across_flats_m > 0:
        raise InputError("regular polygon: at least three sides and a positive across-flats width")
    circum = 0.5 * across_flats_m / np.cos(np.pi / sides)
    ang = yaw_rad + np.pi / sides + 2 * np.pi * np.arange(sides) / sides
    return np.column_stack([circum * np.cos(ang), circum * np.sin(ang)])


def _outward(mesh: Mesh) -> Mesh:
    """Flip the winding if the mesh encloses negative volume (so normals point out)."""
    v = mesh.vertices[mesh.faces]
    volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0
    if volume < 0:
        return Mesh(mesh.vertices, mesh.faces[:, ::-1].copy())
    return mesh


def mesh_volume(mesh: Mesh) -> float:
    """Enclosed volume (m³) of a closed mesh."""
    v = mesh.vertices[mesh.faces]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)
