"""MuJoCo ray casting of held-out scenes into gripsense Frames (depth with the product's sensor model, colour, truth).

One ray per pixel (`mujoco.mj_multiRay`, all from the camera centre) against a table plane
(z = 0) and the scene's geoms. MuJoCo intersects meshes by their triangles, so an open cup's
inner wall and floor are seen. Depth is the hit's distance along the optical axis; the
incidence cosine |n . ray| comes from the hit normals MuJoCo returns. The true depth then
goes through `gripsense.camera.sensor.apply_sensor` at the scene's noise level. Colour is a
flat colour per object with Lambert shading from one light above the cell, uint8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.camera.frame import D435I_COLOR_640X480, Frame, Intrinsics, SceneTruth
from gripsense.evaluation.suite import ObjectSpec, Scene

TABLE_RGB = (172, 146, 112)          # assumption: a light wooden bench top
TABLE_HALF_M = 3.0                   # the table plane reaches far beyond the view (rays past it see nothing)
LIGHT_DIR = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])   # assumption: one ceiling light, slightly off axis
AMBIENT = 0.35                       # share of light that does not depend on the surface's slant (assumption)
COLOUR_NOISE = 2.0                   # colour sensor noise, 8-bit levels RMS (assumption)
CUTOFF_M = 10.0                      # rays longer than this hit nothing
GROUP_TARGET, GROUP_TABLE, GROUP_OTHER = 0, 1, 2
SEAM_SHIFT_M = np.array([1.0e-6, 0.7e-6, 0.3e-6])   # the second cast's origin offset (far below a pixel)
SEAM_TOL_M = 1e-4                    # a second hit nearer by more than this replaces a ray that slipped through


def _fmt(values) -> str:
    return " ".join(f"{float(v):.7g}" for v in np.ravel(values))


@dataclass
class RayScene:
    """A compiled MuJoCo model of objects (and maybe the table), ready for ray casting."""

    model: object
    data: object
    geom_owner: np.ndarray    # per geom id: 0 table, k >= 1 the k-th object given
    owner_rgb: np.ndarray     # (objects + 1, 3) colour per owner, row 0 the table

    def cast(self, origin, directions: np.ndarray, groups=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(geom id or -1, distance m or inf, unit normal) for rays from one `origin` along unit `directions` (N,3).

        `groups`: the geom groups to hit (None: all). MuJoCo's ray-triangle test lets about one
        ray in 10^4-10^5 slip through a shared edge or a pole of a mesh (seen on the revolved
        meshes: a hole in a can's lid), so every ray is cast twice, the second time from an
        origin 1 um aside, and the nearer hit is kept."""
        first = self._cast(np.asarray(origin, float), directions, groups)
        second = self._cast(np.asarray(origin, float) + SEAM_SHIFT_M, directions, groups)
        use = second[1] < first[1] - SEAM_TOL_M
        return (np.where(use, second[0], first[0]), np.where(use, second[1], first[1]),
                np.where(use[:, None], second[2], first[2]))

    def _cast(self, origin, directions, groups):
        import mujoco

        n = len(directions)
        gid = np.full(n, -1, dtype=np.int32)
        dist = np.full(n, -1.0)
        normal = np.zeros(n * 3)
        mask = None
        if groups is not None:
            mask = np.zeros(6, dtype=np.uint8)
            mask[list(groups)] = 1
        mujoco.mj_multiRay(self.model, self.data, np.asarray(origin, float), np.ascontiguousarray(directions, float).ravel(),
                           mask, 1, -1, gid, dist, normal, n, float(np.linalg.norm(origin)) + CUTOFF_M)
        dist = np.where(gid >= 0, dist, np.inf)
        return gid, dist, normal.reshape(n, 3)


def build_scene(objects: list[tuple[ObjectSpec, np.ndarray, int]], table: bool = True) -> RayScene:
    """Compile (spec, T_base_object, geom group) items, and the table plane at z = 0 when `table`."""
    import mujoco

    assets, geoms, owners = [], [], []
    if table:
        geoms.append(f'<geom type="plane" size="{TABLE_HALF_M} {TABLE_HALF_M} 0.01" group="{GROUP_TABLE}"/>')
        owners.append(0)
    rgb = [TABLE_RGB]
    for k, (spec, T, group) in enumerate(objects, start=1):
        rgb.append(spec.colour_rgb)
        for j, part in enumerate(spec.parts):
            Tg = np.asarray(T, float) @ part.T
            q = Rotation.from_matrix(Tg[:3, :3]).as_quat()      # x, y, z, w
            pose = f'pos="{_fmt(Tg[:3, 3])}" quat="{_fmt([q[3], q[0], q[1], q[2]])}" group="{group}"'
            if part.kind == "mesh":
                name = f"m{k}_{j}"
                # inertia="convex": the volume of the hull, which every closed mesh has (the mass is never used).
                assets.append(f'<mesh name="{name}" vertex="{_fmt(part.mesh.vertices)}" '
                              f'face="{" ".join(str(int(i)) for i in part.mesh.faces.ravel())}" inertia="convex"/>')
                geoms.append(f'<geom type="mesh" mesh="{name}" {pose}/>')
            else:
                geoms.append(f'<geom type="{part.kind}" size="{_fmt(part.size)}" {pose}/>')
            owners.append(k)
    xml = ("<mujoco><compiler inertiafromgeom=\"false\"/><asset>" + "".join(assets) + "</asset><worldbody>"
           + "".join(geoms) + "</worldbody></mujoco>")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return RayScene(model, data, np.asarray(owners, dtype=np.int32), np.asarray(rgb, dtype=float))


_DIRS: dict[Intrinsics, np.ndarray] = {}


def pixel_rays(K: Intrinsics) -> np.ndarray:
    """(H*W, 3) unit ray directions in the camera frame (OpenCV), through pixel centres, row-major."""
    if K not in _DIRS:
        u, v = np.meshgrid(np.arange(K.width, dtype=float), np.arange(K.height, dtype=float))
        d = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
        _DIRS[K] = d / np.linalg.norm(d, axis=1, keepdims=True)
    return _DIRS[K]


@dataclass
class Rendered:
    """A rendered scene: the Frame the product sees, and what the renderer knows."""

    frame: Frame
    depth_true_m: np.ndarray     # (H,W) float32, 0 where nothing was hit
    owner: np.ndarray            # (H,W) int: 0 table or nothing, 1 the target, 2.. the other objects
    incidence_cos: np.ndarray    # (H,W) |cos| between ray and surface normal
    render_s: float              # seconds spent casting rays and shading


def render_true(ray_scene: RayScene, T_base_camera: np.ndarray, K: Intrinsics):
    """Noise-free (depth along the optical axis, owner, incidence cosine, normals) for a camera pose."""
    d_cam = pixel_rays(K)
    R, t = T_base_camera[:3, :3], T_base_camera[:3, 3]
    d_base = d_cam @ R.T
    gid, dist, normal = ray_scene.cast(t, d_base)
    hit = gid >= 0
    depth = np.where(hit, dist * d_cam[:, 2], 0.0)
    owner = np.where(hit, ray_scene.geom_owner[np.maximum(gid, 0)], 0)
    cos = np.where(hit, np.abs(np.einsum("ij,ij->i", normal, d_base)), 1.0)
    shape = (K.height, K.width)
    return depth.reshape(shape), owner.reshape(shape), cos.reshape(shape), normal.reshape(*shape, 3)


def shade(owner: np.ndarray, normal: np.ndarray, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(H,W,3) uint8: flat colour per owner, Lambert-shaded by one light, plus a little sensor noise."""
    lambert = np.abs(normal @ LIGHT_DIR)
    lambert = np.where(np.linalg.norm(normal, axis=-1) > 0, lambert, 1.0)
    light = AMBIENT + (1 - AMBIENT) * lambert
    colour = rgb[owner] * light[..., None] + rng.normal(0.0, COLOUR_NOISE, owner.shape + (3,))
    return np.clip(np.round(colour), 0, 255).astype(np.uint8)


def sensor_model(noise_mm: float):
    """The product's sensor condition for this noise level (`rmsNmm`), or the nominal model scaled to it."""
    from gripsense.camera import sensor

    conditions = getattr(sensor, "SENSOR_CONDITIONS", None) or {}
    key = f"rms{noise_mm:g}mm"
    if key in conditions:
        return conditions[key]
    return sensor.SensorModel().with_rms_at(noise_mm / 1000.0)


def render(scene: Scene, K: Intrinsics = D435I_COLOR_640X480) -> Rendered:
    """The Frame the product sees for `scene` (sensor noise seeded by scene.seed), with its truth."""
    import time

    from gripsense.camera.sensor import apply_sensor

    t0 = time.perf_counter()
    items = [(scene.target.spec, scene.target.T_base_object, GROUP_TARGET)]
    items += [(o.spec, o.T_base_object, GROUP_OTHER) for o in scene.others]
    rays = build_scene(items)
    depth, owner, cos, normal = render_true(rays, scene.T_base_camera, K)
    rng = np.random.default_rng(scene.seed)
    colour = shade(owner, normal, rays.owner_rgb, rng)
    render_s = time.perf_counter() - t0
    noisy = apply_sensor(depth.astype(np.float32), cos, rng, sensor_model(scene.noise_mm), image_focal_px=K.fx)
    truth = SceneTruth(mask=owner == 1, T_base_object=scene.target.T_base_object, object_name=scene.target.spec.name,
                       T_base_camera=scene.T_base_camera)
    frame = Frame(colour, noisy, K, 0.0, truth)
    return Rendered(frame, depth.astype(np.float32), owner, cos, render_s)


def detector_mask(truth_mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A detector-style mask: the true mask with a ring spilling onto the table (the product's
    `camera.sensor.spill_mask`; a local 1-4 px dilation until that exists)."""
    from gripsense.camera import sensor

    spill = getattr(sensor, "spill_mask", None)
    if spill is not None:
        return spill(truth_mask, rng)
    import cv2

    ring = int(rng.integers(1, 5))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ring + 1, 2 * ring + 1))
    return cv2.dilate(truth_mask.astype(np.uint8), kernel).astype(bool)
