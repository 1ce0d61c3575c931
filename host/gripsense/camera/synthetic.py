"""A simulated eye-in-hand D435i: ray-cast renders of objects on a table, seeded.

The scene is the arm's base frame with the table top at z = 0. Objects rest upright, lying,
inverted or tilted on an edge (`Placement`). Each pixel's ray is cast against the table and
the objects' analytic surfaces (`camera.shapes`); the depth then gets what a RealSense adds
(`camera.sensor`: stereo noise that grows with the square of the distance, 1 mm quantisation,
holes and flying pixels along depth edges, the stereo and projector shadows left of near
objects, stray points, drop-outs). The frame carries the truth (mask and pose) of the target
object. Camera convention: OpenCV / RealSense (x right, y down, z forward), metres.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gripsense.camera.base import Camera
from gripsense.camera.frame import D435I_COLOR_640X480, Frame, Intrinsics, SceneTruth
from gripsense.camera import shapes
from gripsense.camera.sensor import DEPTH_FOCAL_PX, SensorModel, apply_sensor
from gripsense.errors import InputError
from gripsense.objects import ObjectSpec


# Where objects are placed by default: in front of the Lite 6, inside its comfortable reach.
DEFAULT_AREA = ((0.22, 0.34), (-0.12, 0.12))


REST_POSES = ("upright", "lying", "inverted")


@dataclass(frozen=True)
class Placement:
    """An object on the table: at (x_m, y_m), turned yaw_rad about z, in a rest pose.

    rest: "upright" (as it stands), "lying" (on its side, its axis horizontal) or "inverted"
    (upside down); tilt_rad then tips it about the horizontal axis at tilt_azimuth_rad (from
    its yawed x axis), so it rests on an edge. `T_base_object` puts the lowest point on the
    table (z = 0); (x_m, y_m) is where the midpoint of its local z extent lies, which for an
    upright object is its base centre (`camera.shapes.rest_transform`).
    """

    spec: ObjectSpec
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    rest: str = "upright"
    tilt_rad: float = 0.0
    tilt_azimuth_rad: float = 0.0

    def __post_init__(self):
        if self.rest not in REST_POSES:
            raise InputError(f"unknown rest pose {self.rest!r} for {self.spec.name}: use one of {', '.join(REST_POSES)}")
        if not 0.0 <= self.tilt_rad < np.pi / 2:
            raise InputError(f"tilt {self.tilt_rad} rad for {self.spec.name}: give 0 <= tilt_rad < pi/2")

    @property
    def upright(self) -> bool:
        """Standing on its base, untilted (the only pose before issue 11)."""
        return self.rest == "upright" and self.tilt_rad == 0.0

    @property
    def T_base_object(self) -> np.ndarray:
        if not self.upright:
            return shapes.rest_transform(self.spec, self.x_m, self.y_m, self.yaw_rad, self.rest,
                                         self.tilt_rad, self.tilt_azimuth_rad)
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:2, 3] = self.x_m, self.y_m
        return T

    def geometry(self) -> "shapes.PlacedGeometry":
        """Top height, footprint, body axes and extents of the placed object (`shapes.placed_geometry`)."""
        return shapes.placed_geometry(self.spec, self.T_base_object)


def random_placement(spec: ObjectSpec, rng: np.random.Generator | int,
                     area: tuple[tuple[float, float], tuple[float, float]] = DEFAULT_AREA) -> Placement:
    """A placement drawn uniformly in `area` ((x_min, x_max), (y_min, y_max)) with a random yaw."""
    rng = np.random.default_rng(rng)
    (x0, x1), (y0, y1) = area
    return Placement(spec, float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                     float(rng.uniform(-np.pi, np.pi)))


def look_at(eye: Sequence[float], target: Sequence[float], image_up: Sequence[float]) -> np.ndarray:
    """4x4 T_base_camera of an OpenCV camera at `eye` looking at `target`, `image_up` pointing up in the image."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, image_up))
    z = target - eye
    if np.linalg.norm(z) < 1e-9:
        raise InputError("camera eye and target coincide: move the camera away from the point it looks at")
    z /= np.linalg.norm(z)
    y = -(up - (up @ z) * z)
    if np.linalg.norm(y) < 1e-9:
        raise InputError("image_up is parallel to the viewing direction: choose another up vector")
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


def overhead_view(x_m: float, y_m: float, height_m: float = 0.35, tilt_rad: float = 0.0,
                  azimuth_rad: float = 0.0, target_z_m: float = 0.0) -> np.ndarray:
    """T_base_camera of a camera `height_m` above the table looking at (x_m, y_m, target_z_m).

    tilt_rad = 0 looks straight down; a tilt moves the camera back along the azimuth (0: base
    -x, towards the robot) so it looks at the point obliquely, as an eye-in-hand camera
    does from the arm's observation pose. The image's up direction points along the azimuth.
    """
    if height_m <= target_z_m:
        raise InputError(f"camera height {height_m} m is not above the target: give height_m > {target_z_m}")
    direction = np.array([np.cos(azimuth_rad), np.sin(azimuth_rad), 0.0])
    back = (height_m - target_z_m) * np.tan(tilt_rad)
    eye = np.array([x_m, y_m, height_m]) - back * direction
    return look_at(eye, (x_m, y_m, target_z_m), direction if tilt_rad < 1e-6 else (0.0, 0.0, 1.0))


def _pixel_rays(intr: Intrinsics) -> np.ndarray:
    """Unit ray directions (H*W, 3) in the camera frame through each pixel centre."""
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    d = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u, dtype=float)], axis=-1)
    d = d.reshape(-1, 3)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@dataclass
class Render:
    """Noise-free render: colour, depth along the optical axis, and per-pixel placement index (-1 table)."""

    color_rgb: np.ndarray
    depth_m: np.ndarray
    ids: np.ndarray
    incidence_cos: np.ndarray


def render(placements: Sequence[Placement], T_base_camera: np.ndarray, intrinsics: Intrinsics,
           rng: np.random.Generator, table_rgb: tuple[int, int, int] = (150, 140, 125)) -> Render:
    """Ray-cast the table and `placements` from the camera; colours get shading and sensor noise."""
    T = np.asarray(T_base_camera, dtype=float)
    if T.shape != (4, 4):
        raise InputError(f"T_base_camera has shape {T.shape}: expected a 4x4 homogeneous transform")
    H, W = intrinsics.height, intrinsics.width
    d_cam = _pixel_rays(intrinsics)
    d_base = d_cam @ T[:3, :3].T
    eye = T[:3, 3]
    if eye[2] <= 0:
        raise InputError(f"camera is at z = {eye[2]:.3f} m, below the table top: place it above z = 0")

    t_best = np.full(len(d_base), np.inf)
    ids = np.full(len(d_base), -1, dtype=np.int32)
    normals = np.zeros_like(d_base)
    normals[:, 2] = 1.0
    # The table: the plane z = 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = np.where(d_base[:, 2] < -1e-9, -eye[2] / d_base[:, 2], np.inf)
    t_best = t_table.copy()

    for index, placement in enumerate(placements):
        Tbo = placement.T_base_object
        R, p = Tbo[:3, :3], Tbo[:3, 3]
        o_local = R.T @ (eye - p)
        d_local = d_base @ R          # rows: R^T d
        zc, rad = shapes.bounding_radius(placement.spec)
        oc = o_local - np.array([0.0, 0.0, zc])
        b = d_local @ oc
        candidates = np.nonzero(b * b - (oc @ oc - rad * rad) >= 0)[0]
        if len(candidates) == 0:
            continue
        t, n_local = shapes.intersect(placement.spec, o_local, d_local[candidates], closed=not placement.upright)
        closer = t < t_best[candidates]
        hit = candidates[closer]
        t_best[hit] = t[closer]
        ids[hit] = index
        normals[hit] = n_local[closer] @ R.T

    depth = (t_best * d_cam[:, 2]).reshape(H, W)
    depth = np.where(np.isfinite(depth), depth, 0.0)
    cos_inc = np.abs(np.einsum("ij,ij->i", normals, d_base)).reshape(H, W)

    # Colour: Lambertian shading under a light above and behind the camera, a faint table grain.
    light = np.array([0.3, -0.2, 1.0])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.abs(normals @ light)
    palette = np.array([p.spec.colour_rgb for p in placements] + [table_rgb], dtype=float)
    base_rgb = palette[ids]        # id -1 picks the table's colour (the last row)
    hits = eye + np.where(np.isfinite(t_best), t_best, 0.0)[:, None] * d_base
    phase = rng.uniform(0, 2 * np.pi, 3)
    grain = (np.sin(hits[:, 0] * 180 + phase[0] + 3 * np.sin(hits[:, 1] * 40 + phase[1])) * 6
             + np.sin(hits[:, 1] * 23 + phase[2]) * 4)
    rgb = base_rgb * shade[:, None] + np.where(ids < 0, grain, 0.0)[:, None]
    rgb = rgb.reshape(H, W, 3) + rng.normal(0.0, 2.5, (H, W, 3))
    return Render(np.clip(rgb, 0, 255).astype(np.uint8), depth.astype(np.float32), ids.reshape(H, W), cos_inc)


def add_depth_noise(depth_m: np.ndarray, incidence_cos: np.ndarray, rng: np.random.Generator,
                    focal_px: float = DEPTH_FOCAL_PX) -> np.ndarray:
    """What a nominal D435i does to true depth (`camera.sensor.apply_sensor` with its default model)."""
    return apply_sensor(depth_m, incidence_cos, rng, SensorModel(focal_px=focal_px))


class SyntheticCamera(Camera):
    """A camera that renders `placement` (the target) and optional distractors `others`, seeded.

    `sensor` is the depth error model (None: `SensorModel()`, the nominal D435i; see
    `camera.sensor.SENSOR_CONDITIONS`); `noise=False` gives the exact depth whatever `sensor` is.
    Frame k of a camera built with the same arguments is the same on every run.
    """

    def __init__(self, placement: Placement, T_base_camera: np.ndarray, seed: int,
                 intrinsics: Intrinsics = D435I_COLOR_640X480, noise: bool = True,
                 others: Sequence[Placement] = (), table_rgb: tuple[int, int, int] = (150, 140, 125),
                 sensor: SensorModel | None = None):
        self.placement = placement
        self.others = tuple(others)
        self.T_base_camera = np.asarray(T_base_camera, dtype=float)
        if self.T_base_camera.shape != (4, 4):
            raise InputError(f"T_base_camera has shape {self.T_base_camera.shape}: expected 4x4")
        if sensor is not None and not isinstance(sensor, SensorModel):
            raise InputError(f"sensor must be a camera.sensor.SensorModel (or None for the nominal D435i), "
                             f"got {type(sensor).__name__}")
        self.intrinsics = intrinsics
        self.noise = noise
        self.sensor = SensorModel() if sensor is None else sensor
        self.table_rgb = table_rgb
        self._seed = seed
        self._count = 0
        self._closed = False

    def _render(self) -> tuple[Frame, np.ndarray]:
        if self._closed:
            raise InputError("synthetic camera is closed: create a new one to capture again")
        rng = np.random.default_rng([self._seed, self._count])
        r = render((self.placement, *self.others), self.T_base_camera, self.intrinsics, rng, self.table_rgb)
        depth = apply_sensor(r.depth_m, r.incidence_cos, rng, self.sensor, image_focal_px=self.intrinsics.fx) \
            if self.noise else r.depth_m
        truth = SceneTruth(mask=r.ids == 0, T_base_object=self.placement.T_base_object,
                           object_name=self.placement.spec.name, T_base_camera=self.T_base_camera.copy())
        frame = Frame(r.color_rgb, depth, self.intrinsics, timestamp_s=self._count / 30.0, truth=truth)
        self._count += 1
        return frame, r.ids

    def capture(self) -> Frame:
        return self._render()[0]

    def capture_instances(self) -> tuple[Frame, np.ndarray]:
        """A frame plus the per-pixel placement index (0 target, 1.. others, -1 table)."""
        return self._render()

    def close(self) -> None:
        self._closed = True


def scene_camera(object_name: str, seed: int, height_m: float | None = None, tilt_rad: float = 0.0,
                 noise: bool = True) -> SyntheticCamera:
    """A ready scene: the named object at a seeded random placement, the camera looking down at it.

    The default height keeps the object's top at least 25 cm from the lens, beyond the D435i's
    minimum depth.
    """
    from gripsense.objects import get_object

    spec = get_object(object_name)
    rng = np.random.default_rng(seed)
    placement = random_placement(spec, rng)
    if height_m is None:
        height_m = max(0.35, spec.top_height_m + 0.25)
    view = overhead_view(placement.x_m, placement.y_m, height_m=height_m, tilt_rad=tilt_rad,
                         azimuth_rad=float(rng.uniform(-0.3, 0.3)))
    return SyntheticCamera(placement, view, seed=seed, noise=noise)
