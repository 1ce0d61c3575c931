"""The held-out perception suite: its objects (every number in one table below) and its seeded scenes.

Nothing here comes from the project's training generator (camera.shapes, camera.synthetic,
objects, grasp.annotate): the paper's five objects are described again from their stated
sizes, and 30 more objects in 11 families go beyond them. Each object is a list of MuJoCo
primitives (box, sphere, cylinder) or meshes made in `meshes.py`, in an object frame with z
up and the base at z = 0; `rest_euler_xyz` turns it before it rests on the table (a tilted
box, a pen lying down) and the resting height is computed, not assumed.

Scenes: every object at `placements` random positions in the pick area (x 0.22-0.33 m,
y -0.09..0.09 m, data/cell.example.toml) with a random yaw, seen from the camera where the
pick's initial pose puts it (about 0.475 m above the table looking straight down at the pick
area's centre) moved by a small seeded perturbation. Two scene families are reported apart:
"touching" (the target touching, or 3 mm from, a second object) and "edge_cut" (the target
partly outside the image). Every scene is drawn at every noise level with the same
placement, so the noise levels compare the same scenes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import zlib

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.errors import InputError
from gripsense.evaluation.meshes import Mesh, prism, regular_polygon, revolve

PICK_AREA_X_M = (0.22, 0.33)      # data/cell.example.toml [pick_area]
PICK_AREA_Y_M = (-0.09, 0.09)
INITIAL_JOINTS_DEG = (0.0, 38.0, 131.4, 0.0, 93.4, 0.0)   # data/cell.example.toml [arm] initial_joints_deg
CAMERA_SHIFT_M = 0.005            # assumption: camera position perturbation, uniform +-5 mm per axis (arm repeatability and hand-eye spread)
CAMERA_TURN_RAD = np.radians(1.5)  # assumption: camera orientation perturbation, up to 1.5 deg about a random axis
PAIR_GAPS_M = (0.0, 0.003)        # the touching pair: touching, and 3 mm apart
EDGE_INWARD = (0.0, 0.5)          # edge cut: the centre sits this share of the half-width inside the image edge (25-50 % out of view)
SPECIAL_FAMILIES = ("touching", "edge_cut")


@dataclass(frozen=True, eq=False)
class Part:
    """One MuJoCo geom of an object, in the object frame (metres, radians)."""

    kind: str                              # "box" | "sphere" | "cylinder" | "mesh"
    size: tuple[float, ...] = ()           # box: half extents; sphere: (r,); cylinder: (r, half length along its z)
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mesh: Mesh | None = None

    @property
    def T(self) -> np.ndarray:
        """4x4 object-frame pose of the geom."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", self.euler_xyz).as_matrix()
        T[:3, 3] = self.pos
        return T

    def support_points(self) -> np.ndarray:
        """Points (geom frame) whose lowest one is the geom's lowest point under any rotation (for resting)."""
        if self.kind == "box":
            hx, hy, hz = self.size
            return np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        if self.kind == "cylinder":
            r, hl = self.size
            a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
            ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
            return np.vstack([np.column_stack([ring, np.full(360, z)]) for z in (-hl, hl)])
        if self.kind == "sphere":
            return np.zeros((1, 3))        # handled with the radius in `lowest_z`
        return self.mesh.vertices

    def flat_normals(self) -> np.ndarray:
        """Unit normals (geom frame) of the geom's flat faces."""
        if self.kind == "box":
            return np.vstack([np.eye(3), -np.eye(3)])
        if self.kind == "cylinder":
            return np.array([[0, 0, 1.0], [0, 0, -1.0]])
        if self.kind == "sphere":
            return np.zeros((0, 3))
        return self.mesh.flat_normals()


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """A held-out object: its parameters (as described), its geoms and how it rests."""

    name: str
    family: str
    params: dict                           # the describing numbers, metres/degrees, for the report
    parts: tuple[Part, ...]
    colour_rgb: tuple[int, int, int]
    rest_euler_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)   # turned like this before resting on the table

    @property
    def T_rest(self) -> np.ndarray:
        """4x4 from the object frame to its resting frame: turned, then lifted so its lowest point is at z = 0."""
        R = Rotation.from_euler("xyz", self.rest_euler_xyz).as_matrix()
        lowest = np.inf
        for part in self.parts:
            Tp = part.T
            pts = part.support_points() @ (R @ Tp[:3, :3]).T + R @ Tp[:3, 3]
            low = pts[:, 2].min() - (part.size[0] if part.kind == "sphere" else 0.0)
            lowest = min(lowest, low)
        T = np.eye(4)
        T[:3, :3] = R
        T[2, 3] = -lowest
        return T


# ---- the objects ---------------------------------------------------------------------------------

def _box(name, family, sx, sy, sz, colour, **kw) -> ObjectSpec:
    return ObjectSpec(name, family, {"size_m": [sx, sy, sz], **kw.pop("params", {})},
                      (Part("box", (sx / 2, sy / 2, sz / 2), (0, 0, sz / 2)),), colour, **kw)


def _sphere(name, family, r, colour) -> ObjectSpec:
    return ObjectSpec(name, family, {"radius_m": r}, (Part("sphere", (r,), (0, 0, r)),), colour)


def _revolved(name, family, profile, colour, params, **kw) -> ObjectSpec:
    return ObjectSpec(name, family, {**params, "profile_rz_m": [list(p) for p in profile]},
                      (Part("mesh", mesh=revolve(profile)),), colour, **kw)


def _bottle(name, r, body_h, neck_r, shoulder_top, neck_top, cap_r, height, colour) -> ObjectSpec:
    """A bottle: body with a 3 mm base chamfer, a straight shoulder cone to the neck, a screw cap."""
    profile = [(0, 0), (r - 0.003, 0), (r, 0.003), (r, body_h), (neck_r, shoulder_top), (neck_r, neck_top),
               (cap_r, neck_top), (cap_r, height), (0, height)]
    return _revolved(name, "bottle" if name != "bottle_500ml" else "paper", profile, colour,
                     {"radius_m": r, "height_m": height, "cap_radius_m": cap_r, "neck_radius_m": neck_r})


def _open_cup(name, family, top_r, bottom_r, height, colour, wall=0.001, floor_z=0.006) -> ObjectSpec:
    """An open cup: conical wall `wall` thick, floor at `floor_z` above a recessed base (a paper cup's skirt)."""
    slope = (top_r - bottom_r) / height
    profile = [(bottom_r - wall, 0.0), (bottom_r, 0.0), (top_r, height), (top_r - wall, height),
               (bottom_r - wall + slope * floor_z, floor_z), (0, floor_z), (0, floor_z - wall),
               (bottom_r - wall + slope * (floor_z - wall) - 0.0002, floor_z - wall)]
    return _revolved(name, family, profile, colour, {"top_radius_m": top_r, "bottom_radius_m": bottom_r,
                                                     "height_m": height, "wall_m": wall, "floor_m": floor_z})


def _inverted_cup(name, top_r, bottom_r, height, colour, wall=0.001) -> ObjectSpec:
    """A plastic cup with a flush bottom, upside down: its 2*bottom_r disc faces up."""
    profile = [(0, 0), (bottom_r, 0), (top_r, height), (top_r - wall, height), (bottom_r - wall, wall), (0, wall)]
    return _revolved(name, "cup", profile, colour, {"top_radius_m": top_r, "bottom_radius_m": bottom_r,
                                                    "height_m": height, "wall_m": wall, "upside_down": True},
                     rest_euler_xyz=(np.pi, 0.0, 0.0))


def _prism(name, sides, across_flats, height, colour) -> ObjectSpec:
    return ObjectSpec(name, "prism", {"sides": sides, "across_flats_m": across_flats, "height_m": height},
                      (Part("mesh", mesh=prism(regular_polygon(sides, across_flats), height)),), colour)


def _lying_cylinder(name, r, length, colour) -> ObjectSpec:
    return ObjectSpec(name, "cylinder", {"radius_m": r, "length_m": length, "lying": True},
                      (Part("cylinder", (r, length / 2), (0, 0, 0), (0, np.pi / 2, 0)),), colour)


def _union(name, boxes, colour, params) -> ObjectSpec:
    """Boxes given as (x0, x1, y0, y1, height) footprints, all standing on z = 0, centred on their union's box."""
    b = np.asarray(boxes, float)
    cx, cy = 0.5 * (b[:, 0].min() + b[:, 1].max()), 0.5 * (b[:, 2].min() + b[:, 3].max())
    parts = tuple(Part("box", ((x1 - x0) / 2, (y1 - y0) / 2, h / 2), ((x0 + x1) / 2 - cx, (y0 + y1) / 2 - cy, h / 2))
                  for x0, x1, y0, y1, h in b)
    return ObjectSpec(name, "irregular", {**params, "boxes_m": b.tolist()}, parts, colour)


def _catalogue() -> list[ObjectSpec]:
    """Every object of the suite. Sizes in metres; the reason for each choice in its comment."""
    rad = np.radians
    return [
        # The paper's five, described again from the paper's own numbers.
        _sphere("ball", "paper", 0.034, (214, 64, 52)),                                   # 6.8 cm ball
        _bottle("bottle_500ml", 0.032, 0.140, 0.0135, 0.180, 0.188, 0.015, 0.210, (120, 170, 215)),  # 500 mL, 30 mm cap
        _open_cup("paper_cup", "paper", 0.040, 0.027, 0.095, (236, 232, 220)),             # 8 cm rim, 5.4 cm base
        _box("box", "paper", 0.12, 0.09, 0.06, (196, 150, 92)),                          # 12 x 9 x 6 cm
        _box("wooden_block", "paper", 0.05, 0.05, 0.10, (181, 136, 84)),                  # 5 x 5 x 10 cm, standing
        # Boxes of other sizes (yaw is drawn per placement).
        _box("box_8x6x4", "box", 0.08, 0.06, 0.04, (90, 140, 200)),
        _box("box_10x5x7", "box", 0.10, 0.05, 0.07, (200, 90, 90)),
        _box("box_16x7x5", "box", 0.16, 0.07, 0.05, (120, 180, 110)),
        _box("box_20x4x5", "box", 0.20, 0.04, 0.05, (230, 200, 80)),                      # long and thin
        _box("box_15x3x3", "box", 0.15, 0.03, 0.03, (160, 110, 190)),                     # a 3 cm top: below the cup's 3.4 cm
        _box("box_6x3.5x9", "box", 0.06, 0.035, 0.09, (90, 190, 190)),                    # 3.5 cm top: borderline for the vacuum
        _box("box_14x11x5", "box", 0.14, 0.11, 0.05, (210, 140, 60)),                     # too wide for the jaws, fine for the cup
        # A box leaning 15 deg about its long axis, resting on an edge.
        _box("box_tilted_15deg", "box_tilted", 0.12, 0.05, 0.08, (150, 120, 200),
             rest_euler_xyz=(rad(15.0), 0.0, 0.0), params={"tilt_deg": 15.0}),
        _box("cube_6cm", "cube", 0.06, 0.06, 0.06, (220, 120, 40)),
        _box("cube_3cm", "cube", 0.03, 0.03, 0.03, (60, 160, 90)),                        # 3 cm top: too small for the cup
        # A drink can: flat top inside a 4 mm chamfer (the lid's seam is not modelled).
        _revolved("can_330ml", "can", [(0, 0), (0.030, 0), (0.033, 0.004), (0.033, 0.116), (0.029, 0.122), (0, 0.122)],
                  (200, 200, 210), {"radius_m": 0.033, "height_m": 0.122, "top_radius_m": 0.029}),
        # Bottles of other proportions: a squat jar-like bottle with a 4 cm cap, a slim one.
        _bottle("bottle_wide", 0.040, 0.120, 0.017, 0.150, 0.158, 0.020, 0.178, (140, 200, 150)),
        _bottle("bottle_slim", 0.025, 0.170, 0.010, 0.205, 0.212, 0.0125, 0.230, (110, 150, 230)),
        # Cylinders: upright (4 cm disc on top), lying, and a pen lying down.
        ObjectSpec("cylinder_4x10", "cylinder", {"radius_m": 0.020, "height_m": 0.10},
                   (Part("cylinder", (0.020, 0.05), (0, 0, 0.05)),), (170, 170, 90)),
        _lying_cylinder("cylinder_lying_5x12", 0.025, 0.12, (100, 130, 160)),
        _lying_cylinder("pen", 0.005, 0.14, (40, 60, 150)),                              # 1 cm pen, 14 cm long
        # Spheres from 3 to 7 cm diameter, and a 14 cm ball (wider than the 10 cm opening).
        _sphere("sphere_3cm", "sphere", 0.015, (230, 90, 140)),
        _sphere("sphere_4cm", "sphere", 0.020, (90, 200, 120)),
        _sphere("sphere_5cm", "sphere", 0.025, (240, 170, 60)),
        _sphere("sphere_6cm", "sphere", 0.030, (80, 120, 220)),
        _sphere("sphere_7cm", "sphere", 0.035, (200, 60, 60)),
        _sphere("ball_14cm", "sphere", 0.070, (230, 120, 50)),
        # Cups: a taller open cup (8.8 cm rim, floor 5.1 cm: the tool's 6 cm body meets the wall), and a plastic cup upside down (its 5.4 cm bottom faces up).
        _open_cup("cup_open_large", "cup", 0.044, 0.026, 0.110, (240, 240, 235)),
        _inverted_cup("cup_inverted", 0.040, 0.027, 0.095, (200, 60, 70)),
        # An 18 cm plate: a flat 11.6 cm centre 6 mm up, a rim rising to 2.2 cm.
        _revolved("plate_18cm", "plate", [(0, 0), (0.060, 0), (0.090, 0.020), (0.090, 0.022), (0.087, 0.022),
                                          (0.058, 0.006), (0, 0.006)],
                  (245, 245, 240), {"radius_m": 0.090, "height_m": 0.022, "flat_radius_m": 0.058}),
        # Prisms: three or four across-flats directions, so "the principal axis" is ambiguous.
        _prism("hex_prism_5cm", 6, 0.050, 0.08, (150, 100, 70)),
        _prism("oct_prism_6cm", 8, 0.060, 0.05, (100, 160, 170)),
        _prism("hex_prism_3cm", 6, 0.030, 0.10, (190, 190, 100)),
        # Irregular tops: an L of two boxes, and a step (a tall and a low box end to end).
        _union("l_shape", [(0.0, 0.10, 0.0, 0.04, 0.05), (0.0, 0.03, 0.04, 0.065, 0.05)], (210, 100, 160),
               {"description": "10 x 4 cm arm with a 3 x 2.5 cm arm on one end, 5 cm tall"}),
        _union("step_block", [(0.0, 0.10, 0.0, 0.05, 0.06), (0.10, 0.15, 0.0, 0.05, 0.03)], (120, 200, 200),
               {"description": "10 x 5 x 6 cm and 5 x 5 x 3 cm end to end"}),
    ]


@lru_cache(maxsize=1)
def catalogue() -> dict[str, ObjectSpec]:
    """The suite's objects by name."""
    return {o.name: o for o in _catalogue()}


FAMILIES = ("paper", "box", "box_tilted", "cube", "can", "bottle", "cylinder", "sphere", "cup", "plate",
            "prism", "irregular")
TOUCHING_PAIRS = (("ball", "box"), ("paper_cup", "bottle_500ml"))     # (target, neighbour): the two
EDGE_CUT_OBJECTS = ("box", "bottle_500ml", "cube_6cm", "box_20x4x5")


# ---- scenes -----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Placed:
    """An object where it stands: T_base_object takes object-frame points to the base frame."""

    spec: ObjectSpec
    x_m: float
    y_m: float
    yaw_rad: float

    @property
    def T_base_object(self) -> np.ndarray:
        return place_transform(self.x_m, self.y_m, self.yaw_rad) @ self.spec.T_rest


@dataclass(frozen=True, eq=False)
class Scene:
    """One evaluation scene: a target (and maybe a neighbour) on the table, a camera pose, a noise level."""

    scene_id: str
    family: str                 # the target's family, or "touching" / "edge_cut"
    placement: int
    target: Placed
    others: tuple[Placed, ...]
    T_base_camera: np.ndarray
    noise_mm: float
    seed: int                   # the sensor's seed for this scene
    detail: dict = field(default_factory=dict)   # e.g. {"gap_m": 0.003, "neighbour": "box"} or {"edge": "left"}


def place_transform(x: float, y: float, yaw: float) -> np.ndarray:
    """4x4: turn by yaw about base z, then move to (x, y) on the table."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    T[:2, 3] = (x, y)
    return T


def initial_camera_pose() -> np.ndarray:
    """T_base_camera at the cell's initial pose: the Lite 6 model's flange there and the default mount."""
    from gripsense.arm.kinematics import forward_kinematics
    from gripsense.camera.mount import camera_pose

    flange = forward_kinematics(np.radians(INITIAL_JOINTS_DEG)).as_matrix()
    return camera_pose(flange)


def perturbed_camera(rng: np.random.Generator) -> np.ndarray:
    """The initial camera pose moved by the seeded perturbation (same pose given to the product)."""
    T = initial_camera_pose().copy()
    axis = rng.normal(size=3)
    turn = Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0, CAMERA_TURN_RAD))
    T[:3, :3] = turn.as_matrix() @ T[:3, :3]
    T[:3, 3] += rng.uniform(-CAMERA_SHIFT_M, CAMERA_SHIFT_M, 3)
    return T


def _random_place(spec: ObjectSpec, rng: np.random.Generator) -> Placed:
    return Placed(spec, float(rng.uniform(*PICK_AREA_X_M)), float(rng.uniform(*PICK_AREA_Y_M)),
                  float(rng.uniform(-np.pi, np.pi)))


def _pair(target: ObjectSpec, neighbour: ObjectSpec, gap: float, rng: np.random.Generator) -> tuple[Placed, Placed]:
    """Target in the pick area, the neighbour `gap` away along a direction pointing out of the image
    centre (so the target stays the object nearest the centre, the one a user aims the camera at)."""
    from gripsense.evaluation.truth import object_truth

    t = _random_place(target, rng)
    centre = initial_camera_pose()[:2, 3]
    out = np.array([t.x_m, t.y_m]) - centre
    base = np.arctan2(out[1], out[0]) if np.linalg.norm(out) > 0.01 else rng.uniform(-np.pi, np.pi)
    theta = base + rng.uniform(-np.pi / 4, np.pi / 4)
    u = np.array([np.cos(theta), np.sin(theta)])
    yaw_n = theta                          # the neighbour's x axis along u: a box shows it a face
    reach_t = object_truth(target).support(theta - t.yaw_rad)
    reach_n = object_truth(neighbour).support(np.pi)      # along -x of the neighbour, i.e. back towards the target
    d = reach_t + reach_n + gap
    pos_t = object_truth(target).centre_offset(t.yaw_rad)
    pos_n = object_truth(neighbour).centre_offset(yaw_n)
    target_xy = np.array([t.x_m, t.y_m]) + pos_t
    n_xy = target_xy + d * u - pos_n
    return t, Placed(neighbour, float(n_xy[0]), float(n_xy[1]), float(yaw_n))


def _edge_cut(spec: ObjectSpec, rng: np.random.Generator) -> tuple[Placed, str]:
    """The target standing across one image edge (seen from the nominal camera at its top's height)."""
    from gripsense.camera.frame import D435I_COLOR_640X480 as K
    from gripsense.evaluation.truth import object_truth

    truth = object_truth(spec)
    T = initial_camera_pose()
    yaw = float(rng.uniform(-np.pi, np.pi))
    edge = ("left", "right", "top", "bottom")[int(rng.integers(4))]
    # Pixel direction of the edge, and the base-frame direction the image edge lies along.
    u, v = {"left": (-0.5, K.cy), "right": (K.width - 0.5, K.cy), "top": (K.cx, -0.5), "bottom": (K.cx, K.height - 0.5)}[edge]
    ray_cam = np.array([(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0])
    ray = T[:3, :3] @ ray_cam
    z_top = truth.top_z
    s = (z_top - T[2, 3]) / ray[2]
    at_edge = T[:3, 3] + s * ray                     # where the image edge meets the object's top height
    inward = T[:3, :3] @ np.array({"left": (1, 0, 0), "right": (-1, 0, 0), "top": (0, 1, 0), "bottom": (0, -1, 0)}[edge], float)
    inward = inward[:2] / np.linalg.norm(inward[:2])
    half = truth.support(np.arctan2(-inward[1], -inward[0]) - yaw)
    xy = at_edge[:2] + inward * half * rng.uniform(*EDGE_INWARD) - truth.centre_offset(yaw)
    return Placed(spec, float(xy[0]), float(xy[1]), yaw), edge


def build_suite(seed: int = 0, placements: int = 3, noise_mm=(1.0, 2.0), families=None, objects=None) -> list[Scene]:
    """Every scene of the suite, seeded: the same seed, placements and filters give the same scenes."""
    cat = catalogue()
    known = set(FAMILIES) | set(SPECIAL_FAMILIES)
    families = tuple(families) if families else tuple(FAMILIES) + SPECIAL_FAMILIES
    for f in families:
        if f not in known:
            raise InputError(f"--families: unknown family {f!r}: choose from {', '.join(sorted(known))}")
    if objects:
        for o in objects:
            if o not in cat:
                raise InputError(f"--objects: unknown object {o!r}: choose from {', '.join(cat)}")
    if placements < 1:
        raise InputError(f"--placements {placements}: give at least 1")
    if not noise_mm:
        raise InputError("--noise: give at least one noise level in mm, e.g. 1,2")
    wanted = (lambda name: name in objects) if objects else (lambda name: True)

    layouts: list[tuple[str, int, Placed, tuple[Placed, ...], dict]] = []
    for k, spec in enumerate(cat.values()):
        if spec.family in families and wanted(spec.name):
            for p in range(placements):
                rng = np.random.default_rng([seed, 1, k, p])
                layouts.append((spec.family, p, _random_place(spec, rng), (), {}))
    if "touching" in families:
        for k, (a, b) in enumerate(TOUCHING_PAIRS):
            if not wanted(a):
                continue
            for g, gap in enumerate(PAIR_GAPS_M):
                for p in range(placements):
                    rng = np.random.default_rng([seed, 2, k, g, p])
                    t, n = _pair(cat[a], cat[b], gap, rng)
                    layouts.append(("touching", p, t, (n,), {"neighbour": b, "gap_m": gap}))
    if "edge_cut" in families:
        for k, name in enumerate(EDGE_CUT_OBJECTS):
            if not wanted(name):
                continue
            for p in range(placements):
                rng = np.random.default_rng([seed, 3, k, p])
                t, edge = _edge_cut(cat[name], rng)
                layouts.append(("edge_cut", p, t, (), {"edge": edge}))

    scenes = []
    for family, p, target, others, detail in layouts:
        tag = f"{family}/{target.spec.name}" + (f"+{detail['neighbour']}@{detail['gap_m'] * 1000:.0f}mm" if others else "")
        # Camera and sensor seeds come from the scene's name, not its place in the list, so a
        # scene is the same whichever families or objects are asked for.
        key = zlib.crc32(f"{tag}/p{p}".encode())
        cam = perturbed_camera(np.random.default_rng([seed, 4, key]))
        for noise in noise_mm:
            scenes.append(Scene(f"{tag}/p{p}/n{noise:g}", family, p, target, others, cam, float(noise),
                                int(np.random.default_rng([seed, 5, key, int(round(noise * 1000))]).integers(2**31)),
                                detail))
    return scenes
