"""One simulated trial's world: where the object lies and how it differs from the catalogue.

`draw_scenario(object, seed)` is what `gripsense pick --sim` and `gripsense experiment` use.
The ranges are the honest spread of the paper's everyday objects, including the hard cases:
- position: uniform in the cell's pick area (the paper's white rectangle) less a 1 cm margin, so that
  a grasp estimated a few mm off still passes the planner's pick-area check; yaw uniform in 360°;
- mass: bottle 0.15-0.55 kg (empty to nearly full 500 mL), paper cup 0.010-0.130 kg (empty to half
  full of water), others ±20 % of nominal;
- friction: catalogue mu × U(0.7, 1.15): dusty, wet-fingered or greasy surfaces are worse, never
  much better;
- sensors: the emulator's FSR chain draws its own part-to-part gains (±6 %, datasheet), drift and
  noise from the trial seed; the camera draws its depth noise from the trial seed.

Family objects (`family` or `family:<group>`, the groups of `grasp.family_data.GROUPS`, the
ones `dataset synth-grasp --family` trains on; MuJoCo world only): the trial seed draws the group
(for `family`, uniformly over `family_groups()`), then the object (`family.draw_object`: shape,
sizes, mass, friction, stiffness, crush force, from the family's documented ranges and the
group's overrides; no catalogue mass/mu spread on top) and its rest pose and place
(`family.draw_placement`, with the group's rests as the shape allows). The drawn spec is kept
in the scenario (`drawn`), so a trial is reproducible from (name, seed) and readable without
redrawing. No "tilted" rest is drawn: a box or prism leaning on an edge of a bare table is not
at rest, MuJoCo lets it fall onto its base before the first frame (about 10 mm and the whole
tilt), which the world would then count against the pick; groups that only lean (box_tilted)
are left out of `family`.

`profile` (ideal, realistic, harsh: `gripsense experiment --profile`) names the bench errors
(`world/bench_errors.py`) a trial runs under. It is only recorded here: it takes effect when the
trial runs on the MuJoCo world, which draws the errors from it; this world has none.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from gripsense.errors import InputError
from gripsense.objects import OBJECTS, ObjectSpec, get_object

MASS_RANGE_KG = {"bottle": (0.15, 0.55), "paper_cup": (0.010, 0.130)}
MASS_SPREAD = 0.20
MU_FACTOR = (0.70, 1.15)
AREA_MARGIN_M = 0.01
FAMILY = "family"                 # --objects family: a group drawn per trial; family:<group>: that group
FAMILY_RESTS = ("upright", "lying", "inverted")   # not "tilted": see the module docstring


def family_groups() -> dict:
    """The family groups the experiment draws (`grasp.family_data.GROUPS` with a rest it can take)."""
    from gripsense.grasp.family_data import GROUPS
    from gripsense.family import FAMILIES
    return {n: g for n, g in GROUPS.items() if any(r in FAMILY_RESTS for r in (g.rests or FAMILIES[g.family].rests))}


def is_family(name: str) -> bool:
    """True for `family` and `family:<group>` (checked or not)."""
    return name == FAMILY or name.startswith(FAMILY + ":")


def check_object(name: str) -> str:
    """The canonical object name: a catalogue object, `family` or `family:<group>`; else a one-line error."""
    key = name.strip().lower()
    if is_family(key):
        group = key.split(":", 1)[1] if ":" in key else None
        if group is None or group in family_groups():
            return key
    elif key.replace("-", "_").replace(" ", "_") in OBJECTS or key == "cup":
        return get_object(key).name
    raise InputError(f"unknown object {name!r}: choose one of {', '.join(OBJECTS)}, {FAMILY} (a family group drawn "
                     f"per trial) or {FAMILY}:GROUP with GROUP one of {', '.join(family_groups())}")


@dataclass(frozen=True)
class Scenario:
    """A seeded trial: object, pose on the table, and physical variation."""

    object: str
    seed: int
    x_m: float
    y_m: float
    yaw_rad: float
    mass_kg: float
    mu: float
    profile: str = "realistic"     # recorded only: the MuJoCo world draws its bench errors from it
    rest: str = "upright"          # camera.synthetic.Placement's rest pose: upright, lying, inverted
    tilt_rad: float = 0.0          # and its lean on an edge (Placement.tilt_rad, tilt_azimuth_rad)
    tilt_azimuth_rad: float = 0.0
    drawn: dict | None = None      # a family object: its ObjectSpec fields (None: the catalogue's `object`)

    @property
    def spec(self) -> ObjectSpec:
        if self.drawn is None:
            return get_object(self.object)
        d = dict(self.drawn)
        d["size_m"], d["colour_rgb"] = tuple(d["size_m"]), tuple(d["colour_rgb"])
        return ObjectSpec(**d)

    @property
    def upright(self) -> bool:
        return self.rest == "upright" and self.tilt_rad == 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def draw_scenario(object_name: str, seed: int, pick_area=((0.22, 0.33), (-0.10, 0.10)),
                  randomise_physics: bool = True, profile: str = "realistic") -> Scenario:
    """The trial `seed` of `object_name`; `randomise_physics=False` keeps catalogue mass and friction.

    `object_name` may be `family` or `family:<group>` (see the module docstring)."""
    name = check_object(object_name)
    if is_family(name):
        return _draw_family(name, seed, pick_area, profile)
    spec = get_object(name)
    rng = np.random.default_rng([seed, 7919])
    (x0, x1), (y0, y1) = ((lo + AREA_MARGIN_M, hi - AREA_MARGIN_M) for lo, hi in pick_area)
    x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
    yaw = float(rng.uniform(-math.pi, math.pi))
    if randomise_physics:
        lo, hi = MASS_RANGE_KG.get(spec.name, (spec.mass_kg * (1 - MASS_SPREAD), spec.mass_kg * (1 + MASS_SPREAD)))
        mass = float(rng.uniform(lo, hi))
        mu = float(spec.friction_mu * rng.uniform(*MU_FACTOR))
    else:
        mass, mu = spec.mass_kg, spec.friction_mu
    return Scenario(spec.name, seed, x, y, yaw, mass, mu, profile)


def _draw_family(name: str, seed: int, pick_area, profile: str) -> Scenario:
    from gripsense.family import FAMILIES, allowed_rests, draw_object, draw_placement
    groups = family_groups()
    rng = np.random.default_rng([seed, 7919, 2])      # a stream of its own: catalogue draws stay as they were
    if name == FAMILY:
        group = list(groups)[int(rng.integers(len(groups)))]
    else:
        group = name.split(":", 1)[1]
    g = groups[group]
    spec = draw_object(g.family, rng, **g.overrides)
    rests = [r for r in (g.rests or FAMILIES[g.family].rests) if r in FAMILY_RESTS and r in allowed_rests(spec)]
    area = tuple((lo + AREA_MARGIN_M, hi - AREA_MARGIN_M) for lo, hi in pick_area)
    pl = draw_placement(spec, rng, area, rests=rests)
    drawn = spec.to_dict()
    drawn["size_m"], drawn["colour_rgb"] = list(spec.size_m), list(spec.colour_rgb)
    return Scenario(f"{FAMILY}:{group}", seed, pl.x_m, pl.y_m, pl.yaw_rad, float(spec.mass_kg), float(spec.friction_mu),
                    profile, pl.rest, float(pl.tilt_rad), float(pl.tilt_azimuth_rad), drawn)
