"""Cluttered scenes for clearing: a seeded generator that drops 3-10 objects onto the table in MuJoCo, and the scene file.

Generation: each object is drawn (half the catalogue's five, half the shape family, `family`), its
mass and friction spread as `pipeline.scenario.draw_scenario` spreads a single trial's, then dropped
one after another from just above whatever lies under them, onto the freest of a few spots near
the pick area's centre, turned off their rest by up to 10 deg, and left to settle (MuJoCo, 1 ms
steps). So they touch, lean on each other and lie as they fall. Whatever a drop pushes out of
the pick area (a ball rolls) is dropped again; after DROP_TRIES it is taken away and the next of
n spare objects drawn with the scene takes its place (`notes` say so, and if n still do not fit).
A scene still short once every spare is used drops the objects taken away once more, in order
(`_add`); a scene the first pass filled is not touched by that.

The scene file (JSON, `SCENE_FORMAT`) holds the settled pose of every object and its full physical
description, so loading it reproduces the scene exactly without simulating the fall again:

    {"format": "gripsense-clear-scene/1", "seed": 3, "objects": [
       {"id": 0, "name": "bottle", "spec": {ObjectSpec fields}, "rest": "lying",
        "position_m": [x, y, z], "quaternion_wxyz": [w, x, y, z]}, ...]}

`position_m` and `quaternion_wxyz` are the object body's frame (its base centre, local z up) in
the base frame with the table top at z = 0; `spec` is the `ObjectSpec` with this object's mass and
friction; `rest` is the rest it was dropped in (for the record: the fall decides how it lies).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from gripsense.atomic import replace_file
from gripsense.camera.synthetic import Placement
from gripsense.errors import InputError
from gripsense.objects import OBJECTS, ObjectSpec

SCENE_FORMAT = "gripsense-clear-scene/1"
MIN_OBJECTS, MAX_OBJECTS = 3, 10
DROP_GAP_M = 0.01            # each object starts this far above whatever lies under its footprint
                             # (a fall from above the whole pile bounces objects off the table)
SETTLE_S = 0.8               # how long each dropped object is left to come to rest
SETTLED_SPEED_M_S = 0.005    # at rest: every object slower than this
DROP_SPREAD = 0.80           # drop spots within this share of the pick area's half-size from its centre
DROP_SPOTS = 24              # candidate drop spots per drop (6 left 5-8 object scenes short: the freest of
                             # few spots was often up a pile, and what fell off it left the area)
DROP_TRIES = 4
SPARES_PER_OBJECT = 3        # objects drawn per object asked for: the rest are spares for those that will not stay
MAX_REST_HEIGHT_M = 0.06     # an object may lean and lie on low ones, not rest on top of a tall pile
MAX_DROP_TURN_DEG = 10.0     # a dropped object is turned off its rest pose by up to this (it lands on an edge)
AREA_MARGIN_M = 0.0          # "inside the pick area": its middle inside it (the planner grasps there)
OBJECT_GROUP = 3             # world.scene: objects are in geom group 3
PARK_PITCH_M = 0.25
PARK_Y_M = 0.6               # objects not yet dropped wait far off the pick area, on the table


@dataclass(frozen=True)
class ClutterObject:
    """One object of a scene: what it is and where it rests (base frame, table top z = 0)."""

    id: int
    spec: ObjectSpec
    rest: str
    position_m: tuple[float, float, float]
    quaternion_wxyz: tuple[float, float, float, float]

    @property
    def name(self) -> str:
        return self.spec.name

    def T_base_object(self) -> np.ndarray:
        T = np.eye(4)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, np.asarray(self.quaternion_wxyz, float))
        T[:3, :3] = R.reshape(3, 3)
        T[:3, 3] = self.position_m
        return T

    def to_dict(self) -> dict:
        spec = self.spec.to_dict()
        spec["size_m"], spec["colour_rgb"] = list(spec["size_m"]), list(spec["colour_rgb"])
        return {"id": self.id, "name": self.name, "spec": spec, "rest": self.rest,
                "position_m": [float(v) for v in self.position_m],
                "quaternion_wxyz": [float(v) for v in self.quaternion_wxyz]}


@dataclass(frozen=True)
class ClutterScene:
    """A cluttered table: its seed (None: made by hand) and its objects at rest."""

    seed: int | None
    objects: tuple[ClutterObject, ...]
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"format": SCENE_FORMAT, "seed": self.seed, "objects": [o.to_dict() for o in self.objects],
                "notes": list(self.notes)}


def save_scene(scene: ClutterScene, path: str | Path) -> Path:
    """Write the scene file (atomic: a killed run never leaves half a file)."""
    path = Path(path)
    replace_file(path, json.dumps(scene.to_dict(), indent=1) + "\n")
    return path


def load_scene(path: str | Path) -> ClutterScene:
    """Read a scene file; a bad one gives one line naming the file and what to fix."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"scene file {path} does not exist: give a file `gripsense clear --write-scene` wrote") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"scene file {path} is not readable JSON ({exc}): give a file `gripsense clear` wrote") from None
    if not isinstance(data, dict) or data.get("format") != SCENE_FORMAT:
        raise InputError(f"scene file {path}: its \"format\" is not {SCENE_FORMAT!r}: give a scene file "
                         "`gripsense clear --write-scene` wrote")
    try:
        objects = tuple(_object_from_dict(o) for o in data["objects"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"scene file {path}: an object entry is incomplete ({type(exc).__name__}: {exc}): "
                         "each needs id, spec, rest, position_m and quaternion_wxyz") from None
    if not MIN_OBJECTS <= len(objects) <= MAX_OBJECTS:
        raise InputError(f"scene file {path}: {len(objects)} objects: give {MIN_OBJECTS} to {MAX_OBJECTS}")
    return ClutterScene(data.get("seed"), objects, tuple(data.get("notes", ())))


def _object_from_dict(d: dict) -> ClutterObject:
    spec = dict(d["spec"])
    spec["size_m"], spec["colour_rgb"] = tuple(spec["size_m"]), tuple(spec["colour_rgb"])
    q = [float(v) for v in d["quaternion_wxyz"]]
    p = [float(v) for v in d["position_m"]]
    if len(p) != 3 or len(q) != 4 or not np.all(np.isfinite(p + q)) or abs(np.linalg.norm(q) - 1.0) > 1e-6:
        raise ValueError("position_m needs 3 finite numbers and quaternion_wxyz a unit quaternion")
    return ClutterObject(int(d["id"]), ObjectSpec(**spec), str(d["rest"]), tuple(p), tuple(q))


def clearing_cell_path() -> str:
    """The packaged clearing cell (data/cell.clearing.toml): `clear --sim` and `bench clear` use it
    when no --cell, $GRIPSENSE_CELL or ./cell.toml is given (`pick --sim` keeps the example)."""
    from importlib import resources
    return str(resources.files("gripsense").joinpath("data/cell.clearing.toml"))


def check_count(n: int) -> int:
    if not MIN_OBJECTS <= int(n) <= MAX_OBJECTS:
        raise InputError(f"--objects {n}: give {MIN_OBJECTS} to {MAX_OBJECTS} objects")
    return int(n)


def draw_objects(n: int, seed: int, pick_area, profile: str = "realistic") -> list[tuple[ObjectSpec, str]]:
    """`n` objects (spec with its own mass and friction, rest pose to drop in): half catalogue, half family."""
    from gripsense.pipeline.scenario import draw_scenario
    from gripsense.world.world import with_physics
    rng = np.random.default_rng([seed, 16])
    out = []
    for i in range(n):
        name = list(OBJECTS)[int(rng.integers(len(OBJECTS)))] if rng.random() < 0.5 else "family"
        sc = draw_scenario(name, int(rng.integers(2 ** 31)), pick_area, profile=profile)
        out.append((with_physics(sc.spec, mass_kg=float(sc.mass_kg), friction_mu=float(sc.mu)), sc.rest))
    return out


def generate_scene(n: int, seed: int, cell=None, profile: str = "realistic") -> ClutterScene:
    """A seeded cluttered scene of `n` objects dropped onto the cell's pick area (see the module docstring)."""
    from gripsense.config.cell import load_cell
    cell = load_cell(None) if cell is None else cell
    area = (tuple(cell.pick_area.x_m), tuple(cell.pick_area.y_m))
    # spares: an object that will not stay in the pick area is replaced
    # (one spare each left 8-object scenes short on the clearing cell)
    drawn = draw_objects(SPARES_PER_OBJECT * check_count(n), seed, area, profile)
    world = _parking_world([spec for spec, _ in drawn])
    rng = np.random.default_rng([seed, 16, 1])
    kept: list[int] = []
    notes = []
    replaced: list[int] = []
    for i in range(len(drawn)):
        if len(kept) == n:
            break
        _add(world, i, drawn, kept, replaced, area, rng, notes)
    # A scene still short drops the objects taken away once more, in the order they were: on MuJoCo
    # 4.1.0 one in about 30 of the benchmark's tables kept 6 or 7 of 8 (seed 0 scene 0). A scene
    # filled by the first pass is not touched, so it stays as it was.
    for i in list(replaced):
        if len(kept) == n:
            break
        _add(world, i, drawn, kept, replaced, area, rng, notes)
    if len(kept) < n:
        notes.append(f"{n - len(kept)} of {n} objects would not stay in the pick area, even with {(SPARES_PER_OBJECT - 1) * n} spares")
    objects = []
    for i in kept:
        spec, rest = drawn[i]
        T = world.object_pose(i)
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].reshape(9))
        objects.append(ClutterObject(len(objects), spec, rest, tuple(float(v) for v in T[:3, 3]),
                                     tuple(float(v) for v in q)))
    return ClutterScene(int(seed), tuple(objects), tuple(notes))


def _add(world, i: int, drawn, kept: list[int], replaced: list[int], area, rng, notes: list[str]) -> None:
    """Drop object i onto the pile; whatever will not stay (it, or what it pushed out) is dropped
    again up to DROP_TRIES times, then parked and listed in `replaced`."""
    spec, rest = drawn[i]
    _drop(world, i, spec, rest, area, rng)
    kept.append(i)
    # a drop pushes what is already there: drop again whatever it pushed out, then give up on it
    for _ in range(DROP_TRIES):
        out = [k for k in kept if not _stays(world, k, drawn[k][0], area)]
        if not out:
            break
        for k in out:
            _drop(world, k, drawn[k][0], drawn[k][1], area, rng)
    for k in [k for k in kept if not _stays(world, k, drawn[k][0], area)]:
        notes.append(f"object {k} ({drawn[k][0].name}) would not stay in the pick area: replaced")
        _park(world, k)
        kept.remove(k)
        replaced.append(k)


def _parking_world(specs: list[ObjectSpec]):
    """A world with every object parked in a row far off the pick area, the tool high above it."""
    from gripsense.world.world import World
    parked = [Placement(s, *_park_xy(i)) for i, s in enumerate(specs)]
    return World(parked[0], others=parked[1:], tool="parallel", tcp_pos=(0.0, -0.8, 0.6), seed=0)


def set_object_pose(world, index: int, T: np.ndarray, still: bool = True) -> None:
    """Put object `index` of a `World` at the 4x4 pose `T` (its body frame), at rest unless told otherwise."""
    j = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_JOINT, f"obj{index}_free")
    if j < 0:
        raise InputError(f"world: no object {index}: it has {len(world.objects)}")
    qa, va = int(world.model.jnt_qposadr[j]), int(world.model.jnt_dofadr[j])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(T, float)[:3, :3].reshape(9))
    world.data.qpos[qa:qa + 3] = np.asarray(T, float)[:3, 3]
    world.data.qpos[qa + 3:qa + 7] = q
    if still:
        world.data.qvel[va:va + 6] = 0.0


def _drop(world, i: int, spec: ObjectSpec, rest: str, area, rng) -> None:
    """Drop object i from just above the pile at a spot near the area's centre, turned at random; let it settle."""
    (x0, x1), (y0, y1) = area
    cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    # of a few spots, the one with the least under it: objects land beside the pile, touching and
    # leaning, more than on top of it (a ball dropped on a pile rolls off the table)
    spots = [(cx + float(rng.uniform(-1, 1)) * DROP_SPREAD * hx, cy + float(rng.uniform(-1, 1)) * DROP_SPREAD * hy)
             for _ in range(DROP_SPOTS)]
    x, y = min(spots, key=lambda p: _pile_below(world, i, p, spec))
    # its rest pose as the camera's Placement has it, then a random extra turn of up to 30 deg:
    # it lands on an edge and falls over, or leans on what is below
    pl = Placement(spec, x, y, float(rng.uniform(-math.pi, math.pi)), rest if rest in ("upright", "lying", "inverted") else "upright")
    T = pl.T_base_object.copy()
    axis = rng.normal(size=3)
    axis[2] = 0.0
    angle = float(rng.uniform(0.0, math.radians(MAX_DROP_TURN_DEG)))
    R = np.zeros(9)
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, axis / (np.linalg.norm(axis) + 1e-12), angle)
    mujoco.mju_quat2Mat(R, q)
    T[:3, :3] = R.reshape(3, 3) @ T[:3, :3]
    below = _pile_below(world, i, T[:2, 3], spec)         # parks object i first: its rays see the pile only
    set_object_pose(world, i, T)
    mujoco.mj_forward(world.model, world.data)
    T[2, 3] += below + DROP_GAP_M - _lowest_z(world, i)    # its lowest point just above what is under it
    set_object_pose(world, i, T)
    mujoco.mj_forward(world.model, world.data)
    steps = int(round(SETTLE_S / world.model.opt.timestep))
    for k in range(steps * 3):
        mujoco.mj_step(world.model, world.data)
        if k >= steps and _at_rest(world):
            break


def _pile_below(world, upto: int, xy, spec: ObjectSpec) -> float:
    """The highest object surface under a disc of `spec`'s size round `xy`: rays cast straight down
    onto the objects dropped so far (geom group 3; the table is not in it)."""
    m, d = world.model, world.data
    r = 0.5 * max(spec.top_height_m, 2 * spec.radius_m, float(np.hypot(*spec.size_m[:2])))
    groups = np.zeros(6, np.uint8)
    groups[OBJECT_GROUP] = 1
    geom = np.zeros(1, np.int32)
    top = 0.0
    _park(world, upto)
    for dx in np.linspace(-r, r, 7):
        for dy in np.linspace(-r, r, 7):
            if dx * dx + dy * dy > r * r:
                continue
            dist = mujoco.mj_ray(m, d, np.array([xy[0] + dx, xy[1] + dy, 1.0]), np.array([0.0, 0.0, -1.0]),
                                 groups, 1, -1, geom)
            if dist >= 0 and world._geom_body[int(geom[0])] != world._body[f"obj{upto}"]:
                top = max(top, 1.0 - dist)
    return top


def _lowest_z(world, i: int) -> float:
    """The lowest corner of object i's geoms' bounding boxes now (conservative: at or below the surface)."""
    m, d = world.model, world.data
    signs = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    low = np.inf
    for g in world.objects[i].geom_names:
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        centre, half = m.geom_aabb[gid][:3], m.geom_aabb[gid][3:]
        corners = (signs * half + centre) @ d.geom_xmat[gid].reshape(3, 3).T + d.geom_xpos[gid]
        low = min(low, float(corners[:, 2].min()))
    return low


def _park_xy(i: int) -> tuple[float, float]:
    """Object i's parking spot: rows of five, 25 cm apart, far behind the pick area (no two touch)."""
    return -0.9 + PARK_PITCH_M * (i % 5), PARK_Y_M + PARK_PITCH_M * (i // 5)


def _park(world, i: int) -> None:
    """Take object i off the pile (back to its parking spot) before it is dropped again."""
    T = np.eye(4)
    T[:3, 3] = (*_park_xy(i), 0.3)
    set_object_pose(world, i, T)
    mujoco.mj_forward(world.model, world.data)


def _at_rest(world) -> bool:
    v = world.data.qvel
    for o in world.objects:
        j = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_JOINT, f"{o.name}_free")
        a = int(world.model.jnt_dofadr[j])
        if np.linalg.norm(v[a:a + 3]) > SETTLED_SPEED_M_S:
            return False
    return True


def middle_xy(T: np.ndarray, spec: ObjectSpec) -> np.ndarray:
    """Where an object lies on the table: the middle of its local z extent (a lying can's base is to one side)."""
    return (T[:3, 3] + T[:3, 2] * spec.top_height_m / 2)[:2]


def _stays(world, k: int, spec: ObjectSpec, area) -> bool:
    """Object k rests in the pick area, not high on the pile (its lowest point at most MAX_REST_HEIGHT_M up):
    a pile taller than the camera's near range at the initial pose is not a table to clear."""
    return _inside(world.object_pose(k), spec, area) and _lowest_z(world, k) <= MAX_REST_HEIGHT_M


def _inside(T: np.ndarray, spec: ObjectSpec, area) -> bool:
    (x0, x1), (y0, y1) = area
    x, y = middle_xy(T, spec)
    return x0 + AREA_MARGIN_M <= x <= x1 - AREA_MARGIN_M and y0 + AREA_MARGIN_M <= y <= y1 - AREA_MARGIN_M
