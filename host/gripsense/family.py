"""A parametric family of objects and rest poses for training: boxes, cans, bottles, cups, plates, ... drawn at random, seeded.

`draw_object(family, rng, **range_overrides)` draws one `ObjectSpec` of a family (sizes in
metres, mass, friction, stiffness, crush force) from the ranges in `FAMILIES`; any range can be
overridden, so that whole families and size ranges can be held out of training.
`draw_placement(spec, rng, area, rests)` puts it on the table upright, lying, inverted or
tilted on an edge, as its shape allows, at a random position and yaw. The synthetic camera
(`camera.synthetic.SyntheticCamera`) renders every family; `Placement.geometry()` gives the
closed-form facts (top height, footprint, axes) a grasp label needs.

Ranges are uniform between (low, high); "sides" is a set of choices. Physical values are the
catalogue's where a family contains a catalogue object, published ranges where marked, and
assumptions otherwise; every one is on its own line below.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gripsense.camera import shapes
from gripsense.camera.synthetic import DEFAULT_AREA, Placement, overhead_view
from gripsense.errors import InputError
from gripsense.objects import ObjectSpec

WATER_KG_M3 = 1000.0             # contents of cans and bottles: water-like drinks
TILT_RANGE_RAD = (np.radians(5.0), np.radians(20.0))   # a box leaning on an edge (issue 11: 5-20 deg)


@dataclass(frozen=True)
class Family:
    """One family: its shape, the ranges it is drawn from, and the rest poses it takes by default."""

    name: str
    shape: str
    ranges: Mapping[str, tuple]          # parameter -> (low, high); "sides" -> choices
    rests: tuple[str, ...]               # draw_placement's default: upright, lying, inverted, tilted
    crushable: bool = False              # crush_force_n is drawn (else None: not damageable by the jaws)
    note: str = ""

    def __post_init__(self):
        if self.shape not in shapes.RESTS:
            raise InputError(f"family {self.name!r} has shape {self.shape!r}: use one of {', '.join(shapes.RESTS)}")


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("box", "box", {
        "length_m": (0.04, 0.20),          # assumption: packaging from a tea box to a shoe-box end
        "width_m": (0.03, 0.15),
        "height_m": (0.02, 0.12),
        "density_kg_m3": (100.0, 400.0),   # assumption: filled cardboard packaging (the catalogue box: 230)
        "friction_mu": (0.4, 0.6),         # silicone on cardboard, within the published 0.3-0.8 (catalogue 0.5)
        "stiffness_n_per_m": (1.0e4, 3.0e4),  # assumption, around the catalogue box's 2e4
    }, ("upright", "lying", "tilted"), note="cardboard boxes of many sizes"),
    Family("cube", "box", {
        "side_m": (0.03, 0.08),            # assumption: toy and wooden cubes
        "density_kg_m3": (400.0, 700.0),   # pine about 500 kg/m3 (the catalogue wooden block); hardwood up to 700
        "friction_mu": (0.4, 0.6),         # silicone on wood (catalogue 0.45)
        "stiffness_n_per_m": (3.0e4, 6.0e4),  # assumption, around the wooden block's 5e4
    }, ("upright", "tilted"), note="cubes: square tops, where PCA's axis is ambiguous"),
    Family("cylinder", "cylinder", {
        "radius_m": (0.015, 0.05),         # assumption: tubes, jars, rolls
        "height_m": (0.04, 0.20),
        "density_kg_m3": (300.0, 1000.0),  # assumption
        "friction_mu": (0.3, 0.6),         # silicone on plastic/glass/cardboard, within 0.3-0.8
        "stiffness_n_per_m": (5.0e3, 2.0e4),  # assumption
    }, ("upright", "lying")),
    Family("can", "cylinder", {
        "radius_m": (0.026, 0.042),        # 330 mL drink can 33 mm; food cans up to about 42 mm (retail items)
        "height_m": (0.09, 0.16),
        "fill": (0.0, 1.0),                # share of the inside full of drink
        "shell_kg": (0.013, 0.05),         # assumption: aluminium drink can about 13-15 g, steel food can to 50 g
        "friction_mu": (0.3, 0.5),         # assumption: silicone on painted metal
        "stiffness_n_per_m": (4.0e3, 1.5e4),  # assumption: thin wall
    }, ("upright", "lying"), note="flat-topped cans"),
    Family("bottle", "bottle", {
        "radius_m": (0.028, 0.045),        # 500 mL PET about 32 mm, 1-1.5 L about 40-45 mm (retail items)
        "height_m": (0.15, 0.30),
        "neck_radius_m": (0.012, 0.019),   # PCO-28 cap about 30 mm across; 38 mm caps on wide necks
        "neck_height_m": (0.015, 0.035),   # assumption
        "shoulder_height_m": (0.02, 0.06),  # assumption
        "fill": (0.0, 1.0),
        "shell_kg": (0.015, 0.035),        # assumption: a 500 mL PET bottle with cap weighs about 20 g
        "friction_mu": (0.3, 0.45),        # smooth PET (the catalogue bottle: 0.35)
        "stiffness_n_per_m": (2.0e3, 5.0e3),  # assumption, around the catalogue bottle's 3e3
    }, ("upright", "lying"), note="PET bottles with shoulder, neck and cap: 0.02-0.55 kg for 500 mL"),
    Family("cup", "frustum", {
        "radius_m": (0.03, 0.045),         # rim radius: 180-350 mL paper cups (retail items)
        "bottom_ratio": (0.6, 0.75),       # bottom radius / rim radius (the catalogue cup: 0.675)
        "height_m": (0.07, 0.12),
        "mass_kg": (0.005, 0.012),         # an empty paper cup weighs 5-10 g (the catalogue cup: 12 g)
        "friction_mu": (0.4, 0.6),         # silicone on paper (catalogue 0.5)
        "stiffness_n_per_m": (400.0, 900.0),  # assumption, around the catalogue cup's 600
        "crush_force_n": (3.0, 5.0),       # assumption from squeezing tests of single-wall cups (catalogue 4 N)
    }, ("upright", "inverted", "lying"), crushable=True, note="open paper cups; inverted shows the closed floor"),
    Family("sphere", "sphere", {
        "radius_m": (0.015, 0.045),        # balls 3-9 cm across (ping-pong to tennis ball and a little more)
        "density_kg_m3": (100.0, 1200.0),  # assumption: foam to solid rubber (a tennis ball: about 350)
        "friction_mu": (0.5, 0.8),         # rubber/felt on silicone, the upper part of 0.3-0.8 (catalogue 0.6)
        "stiffness_n_per_m": (3.0e3, 1.5e4),  # assumption, around the catalogue ball's 8e3
    }, ("upright",)),
    Family("prism", "prism", {
        "sides": (3, 5, 6, 8),             # irregular, non-rectangular tops
        "radius_m": (0.025, 0.06),         # circumradius; assumption: blocks and packaging
        "height_m": (0.02, 0.12),
        "density_kg_m3": (300.0, 700.0),   # assumption: wood or plastic
        "friction_mu": (0.4, 0.6),         # assumption, as wood
        "stiffness_n_per_m": (2.0e4, 5.0e4),  # assumption
    }, ("upright", "tilted"), note="regular n-gon prisms"),
    Family("plate", "plate", {
        "radius_m": (0.08, 0.13),          # 16-26 cm plates (retail items)
        "centre_ratio": (0.55, 0.75),      # flat centre radius / rim radius (assumption)
        "height_m": (0.015, 0.035),        # rim height (assumption)
        "mass_kg": (0.15, 0.6),            # assumption: melamine to ceramic dinner plates
        "friction_mu": (0.3, 0.5),         # assumption: silicone on glaze
        "stiffness_n_per_m": (5.0e4, 1.0e5),  # assumption: rigid
    }, ("upright",), note="shallow dishes; most too wide for the 10 cm jaws"),
    Family("pen", "cylinder", {
        "radius_m": (0.004, 0.0075),       # pens and markers 8-15 mm across (retail items)
        "height_m": (0.12, 0.15),          # length
        "mass_kg": (0.005, 0.02),          # assumption
        "friction_mu": (0.3, 0.5),         # assumption: silicone on plastic
        "stiffness_n_per_m": (2.0e4, 5.0e4),  # assumption
    }, ("lying",), note="thin cylinders lying down"),
)}


def _draw(rng: np.random.Generator, spec_range) -> float:
    lo, hi = spec_range
    if lo > hi:
        raise InputError(f"range ({lo}, {hi}) is empty: give (low, high) with low <= high")
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def family_ranges(family: str, **range_overrides) -> dict[str, tuple]:
    """The ranges `draw_object` would use: the family's own with `range_overrides` applied."""
    if family not in FAMILIES:
        raise InputError(f"unknown family {family!r}: choose one of {', '.join(FAMILIES)}")
    fam = FAMILIES[family]
    ranges = dict(fam.ranges)
    for key, value in range_overrides.items():
        if key not in ranges:
            raise InputError(f"family {family!r} has no range {key!r}: use one of {', '.join(ranges)}")
        if key == "sides":
            value = tuple(int(v) for v in (value if isinstance(value, Sequence) else (value,)))
            if not value or min(value) < 3:
                raise InputError(f"sides = {value}: give one or more polygon side counts >= 3")
        elif np.isscalar(value):
            value = (float(value), float(value))
        else:
            value = tuple(float(v) for v in value)
            if len(value) != 2 or value[0] > value[1]:
                raise InputError(f"{family} {key} = {value}: give (low, high) with low <= high, or one number")
        ranges[key] = value
    return ranges


def draw_object(family: str, rng: np.random.Generator | int, **range_overrides) -> ObjectSpec:
    """One object of `family`, its sizes and physics drawn from the family's ranges (seeded).

    `range_overrides` replace ranges by name (see `FAMILIES[family].ranges`): a (low, high) pair
    or one number; "sides" takes the choices, e.g. draw_object("prism", 0, sides=(5,)). The
    object's name is "drawn_<family>" (never a catalogue name) and `spec.family` the family.
    """
    ranges = family_ranges(family, **range_overrides)
    fam = FAMILIES[family]
    rng = np.random.default_rng(rng)
    # Every family draws in the same order: colour, dimensions, physics, so a seed is a seed.
    colour = tuple(int(c) for c in rng.integers(40, 240, 3))
    g = {k: _draw(rng, v) for k, v in ranges.items() if k != "sides"}
    dims: dict = {}
    volume = 0.0
    if family == "box":
        size = (g["length_m"], g["width_m"], g["height_m"])
        dims, volume = {"size_m": size}, float(np.prod(size))
    elif family == "cube":
        dims, volume = {"size_m": (g["side_m"],) * 3}, g["side_m"] ** 3
    elif family in ("cylinder", "can", "pen"):
        dims = {"radius_m": g["radius_m"], "height_m": g["height_m"]}
        volume = np.pi * g["radius_m"] ** 2 * g["height_m"]
    elif family == "bottle":
        body = g["height_m"] - g["neck_height_m"] - g["shoulder_height_m"]
        dims = {"radius_m": g["radius_m"], "height_m": g["height_m"], "neck_radius_m": min(g["neck_radius_m"], g["radius_m"]),
                "neck_height_m": g["neck_height_m"], "shoulder_height_m": g["shoulder_height_m"]}
        volume = np.pi * g["radius_m"] ** 2 * max(body, 0.0)
    elif family == "cup":
        dims = {"radius_m": g["radius_m"], "bottom_radius_m": g["radius_m"] * g["bottom_ratio"], "height_m": g["height_m"]}
    elif family == "sphere":
        dims, volume = {"radius_m": g["radius_m"]}, 4.0 / 3.0 * np.pi * g["radius_m"] ** 3
    elif family == "prism":
        sides = int(rng.choice(ranges["sides"]))
        dims = {"sides": sides, "radius_m": g["radius_m"], "height_m": g["height_m"]}
        volume = 0.5 * sides * g["radius_m"] ** 2 * np.sin(2 * np.pi / sides) * g["height_m"]
    elif family == "plate":
        dims = {"radius_m": g["radius_m"], "bottom_radius_m": g["radius_m"] * g["centre_ratio"], "height_m": g["height_m"]}
    if "mass_kg" in g:
        mass = g["mass_kg"]
    elif "fill" in g:
        mass = g["shell_kg"] + g["fill"] * WATER_KG_M3 * volume
    else:
        mass = g["density_kg_m3"] * volume
    if family == "bottle" and dims["height_m"] - dims["neck_height_m"] - dims["shoulder_height_m"] <= 0:
        raise InputError(f"bottle neck + shoulder ({dims['neck_height_m'] + dims['shoulder_height_m']:.3f} m) "
                         f"leave no body below {dims['height_m']:.3f} m: lower them or raise height_m")
    crush = g["crush_force_n"] if fam.crushable else None
    return ObjectSpec(f"drawn_{family}", fam.shape, mass_kg=float(mass), friction_mu=g["friction_mu"],
                      stiffness_n_per_m=g["stiffness_n_per_m"], crush_force_n=crush, colour_rgb=colour,
                      family=family, **dims)


def allowed_rests(spec: ObjectSpec) -> tuple[str, ...]:
    """The rest poses `draw_placement` may give `spec`: its shape's (`shapes.RESTS`) and, but for
    spheres and plates, "tilted" (upright, leaning on an edge)."""
    own = shapes.RESTS[spec.shape]
    return own + (("tilted",) if spec.shape not in ("sphere", "plate") else ())


def draw_placement(spec: ObjectSpec, rng: np.random.Generator | int,
                   area: tuple[tuple[float, float], tuple[float, float]] = DEFAULT_AREA,
                   rests: Sequence[str] | None = None,
                   tilt_range_rad: tuple[float, float] = TILT_RANGE_RAD) -> Placement:
    """`spec` on the table in one of `rests` (default: its family's; those its shape cannot take
    are skipped), at a uniform position in `area` ((x_min, x_max), (y_min, y_max)) and yaw.

    "tilted" is upright leaning `tilt_range_rad` on an edge: a box or prism about one of its
    edges, a round object about any horizontal axis.
    """
    rng = np.random.default_rng(rng)
    if rests is None:
        rests = FAMILIES[spec.family].rests if spec.family in FAMILIES else shapes.RESTS[spec.shape]
    possible = allowed_rests(spec)
    usable = [r for r in rests if r in possible]
    unknown = [r for r in rests if r not in ("upright", "lying", "inverted", "tilted")]
    if unknown:
        raise InputError(f"unknown rest pose {unknown[0]!r}: use upright, lying, inverted or tilted")
    if not usable:
        raise InputError(f"{spec.name} ({spec.shape}) cannot rest {', '.join(rests)}: use one of {', '.join(possible)}")
    rest = usable[int(rng.integers(len(usable)))]
    (x0, x1), (y0, y1) = area
    x, y, yaw = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-np.pi, np.pi))
    tilt = float(rng.uniform(*tilt_range_rad))
    if spec.shape == "box":
        azimuth = float(rng.integers(4)) * np.pi / 2                    # about an edge along x or y
    elif spec.shape == "prism":
        k = int(rng.integers(spec.sides))                               # about the k-th edge
        azimuth = (2 * k + 1) * np.pi / spec.sides + np.pi / 2
    else:
        azimuth = float(rng.uniform(0.0, 2 * np.pi))
    if rest == "tilted":
        return Placement(spec, x, y, yaw, "upright", tilt, azimuth)
    return Placement(spec, x, y, yaw, rest)


def draw_view(placement: Placement, rng: np.random.Generator | int, max_tilt_rad: float = 0.35,
              height_range_m: tuple[float, float] = (0.40, 0.50)) -> np.ndarray:
    """T_base_camera of an eye-in-hand view of `placement`: above its centre, tilted up to `max_tilt_rad`.

    The height keeps the object's top at least 25 cm from the lens (beyond the D435i's minimum
    depth) whatever `height_range_m` says.
    """
    rng = np.random.default_rng(rng)
    geo = placement.geometry()
    height = max(float(rng.uniform(*height_range_m)), geo.top_height_m + 0.25)
    tilt = float(rng.uniform(0.0, max_tilt_rad))
    azimuth = float(rng.uniform(-0.5, 0.5))
    return overhead_view(float(geo.centre_m[0]), float(geo.centre_m[1]), height_m=height, tilt_rad=tilt,
                         azimuth_rad=azimuth, target_z_m=float(geo.centre_m[2]))
