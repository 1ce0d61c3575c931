"""Object bodies for MuJoCo from the same ObjectSpec the synthetic camera renders: geoms, mass, inertia, friction, damage force.

One description: `camera.shapes` turns an `ObjectSpec` into the analytic surfaces the camera
ray-casts; `geom_parts` here turns the same spec, through the same profile functions
(`shapes.bottle_profile`, the cup's recess and lip constants), into MuJoCo geoms in the same local
frame (origin at the centre of the base, z up). `tests/world/test_bodies.py` casts rays at both
and checks they agree within 1 mm.

Shapes and their geoms:
- sphere, box, cylinder: the MuJoCo primitive (exact);
- bottle (the family's, and the catalogue's cylinder named "bottle", which the camera renders
  with a neck): body cylinder, shoulder as a convex revolved mesh (a cone frustum, 48 sides: the
  flat of a side lies 0.07 mm inside a 32 mm circle), neck and cap as one cylinder;
- frustum (paper cup): the wall as a revolved mesh with its own faces (open at the top, so rays
  look into the cup as the camera's do; collisions use its convex hull, a closed frustum: nothing
  in this project reaches into a cup), plus the rolled lip as a thin cylinder;
- prism: the regular n-gon as a convex mesh; plate: the dish as a revolved mesh (open face up).
Mass is split over the parts by volume (the cup and plate are thin shells: by area), so MuJoCo
computes each part's inertia from its shape and the body's inertia is their sum.

Physical parameters (`physics(spec)`) and their sources are tabled in `PARAMETER_SOURCES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripsense.camera import shapes
from gripsense.emulator import actuator
from gripsense.errors import InputError
from gripsense.objects import ObjectSpec

MESH_SIDES = 48                  # revolved meshes: a 48-gon is within 0.07 mm of a 32 mm circle
PAD_PATCH_RADIUS_M = 0.005       # contact patch of a 2 mm silicone pad under a few N (assumption)

# Damage force: the normal force on the object (across the jaws, or on the cup's lip) that leaves
# it dented, crushed or broken. The cup's comes from its spec (crush_force_n); the others
# (assumptions unless marked) are far above the MG995's ~12 N grip, so only a wrong model or a
# jaw landing on an object could reach them; they exist so that nothing is undamageable.
DAMAGE_FORCE_N = {
    "ball": 150.0,        # ITF tennis-ball deformation test loads 80 N without damage; 150 N assumed
    "bottle": 50.0,       # a 500 mL PET wall dents permanently under a 30 mm pad (assumption)
    "box": 40.0,          # a 0.5 mm folding-carton panel creases under a pad (assumption)
    "wooden_block": 2000.0,  # pine across the grain yields at about 2-5 MPa; 2 MPa x 30 x 30 mm pad
}
# The family's (`gripsense.family`; its cup has its own drawn crush force, 3-5 N):
FAMILY_DAMAGE_FORCE_N = {
    "box": 40.0,          # as the catalogue box: a folding-carton panel creases (assumption)
    "cube": 2000.0,       # as the wooden block: pine and hardwood cubes (2 MPa over a pad, assumption)
    "cylinder": 50.0,     # tubes, jars, rolls: as the PET bottle's wall (assumption; glass and wood far more)
    "can": 80.0,          # an empty drink can's side buckles near 100 N under a narrow pad (assumption)
    "bottle": 50.0,       # as the catalogue bottle (assumption)
    "sphere": 150.0,      # as the ball: the ITF deformation test loads 80 N without damage
    "prism": 2000.0,      # wood or plastic blocks, as the wooden block (assumption)
    "plate": 500.0,       # melamine or ceramic: far above any grip (assumption)
    "pen": 200.0,         # a plastic barrel, about 8-15 mm across, cracks well above any grip (assumption)
}

# Friction with the table (a wooden or laminate work table): sliding mu by surface material,
# published ranges (engineering tables: paper/cardboard on wood 0.3-0.5, PET/plastic on wood or
# laminate 0.2-0.4, wood on wood 0.25-0.5, rubber on wood 0.6-0.8); one value inside each range.
TABLE_MU = {"ball": 0.6, "bottle": 0.3, "paper_cup": 0.4, "box": 0.4, "wooden_block": 0.4}
FAMILY_TABLE_MU = {"box": 0.4, "cube": 0.4, "cylinder": 0.35, "can": 0.3, "bottle": 0.3, "cup": 0.4,
                   "sphere": 0.6, "prism": 0.4, "plate": 0.3, "pen": 0.3}
# Rolling friction on the table, MuJoCo's length (the rolling-resistance lever arm): Crr x radius
# with Crr about 0.01 for a rubber ball on wood (as for rubber on hard floors); 0.1 mm for rigid
# plastic, paper and wood (Crr 0.002-0.005 at 2-5 cm radius). Torsional friction: (2/3) mu a, the
# Coulomb moment of a uniform circular patch of radius a (3 mm on the table, 5 mm on a pad).
BALL_CRR = 0.01
RIGID_ROLL_M = 1.0e-4
TABLE_PATCH_RADIUS_M = 0.003

# Compliance across the jaws. `ObjectSpec.stiffness_n_per_m` is the force across the jaws per
# metre the object's width is squeezed (the emulator's k_obj: force = k * (width - gap)). The
# MG995 in its 4 deg proportional band is itself a spring across the jaws of
#     k_band = stall * efficiency / (4 r^2 band),  r = dx/dtheta = 27.7 mm cos(theta - 60 deg),
# about 3.0e3 N/m at 60 deg and 3.4e3 N/m at the cup's 40 deg (`servo_band_stiffness_n_per_m`):
# the servo and the object are two springs in series, and whichever is softer sets how much
# force a given servo angle puts through the wall. An object well below k_band (the paper cup,
# 600 N/m: a 5 deg step adds ~2.7 N through its wall where a rigid one stalls the servo) must
# have its compliance modelled; an object well above it (box 2e4, wooden block 5e4) changes the
# squeeze by k_band / k (<= 17 %) and stays rigid. COMPLIANT_BELOW_N_PER_M splits the two; the
# catalogue bottle (3e3) and ball (8e3) sit near k_band: see the README's findings for what
# modelling them would change.
COMPLIANT_BELOW_N_PER_M = 1500.0


def servo_band_stiffness_n_per_m(theta_rad: float = math.radians(60.0)) -> float:
    """The MG995's stiffness across the jaws within its proportional band at servo angle theta (N/m).

    Torque stall * dtheta / band on the horn; each jaw gets tau * eta / (2 r) and moves r dtheta,
    so the squeeze (both jaws) is 2 r dtheta: F / squeeze = stall eta / (4 r^2 band)."""
    r = actuator.travel_rate_m_per_rad(theta_rad)
    return actuator.STALL_TORQUE_NM * actuator.EFFICIENCY / (4.0 * r * r * actuator.PROPORTIONAL_BAND_RAD)


def jaw_stiffness_n_per_m(spec: ObjectSpec) -> float | None:
    """The stiffness across the jaws the world models for `spec` (N/m), or None: rigid (see above)."""
    k = spec.stiffness_n_per_m
    if k is None or not math.isfinite(k):
        return None
    if k <= 0.0:
        raise InputError(f"{spec.name} has stiffness_n_per_m {k}: give a positive stiffness (or inf: rigid)")
    return float(k) if k < COMPLIANT_BELOW_N_PER_M else None

PARAMETER_SOURCES = {
    "mass_kg": "ObjectSpec (catalogue: retail items weighed; family: ranges in gripsense.family)",
    "inertia": "MuJoCo, from each geom's shape with the mass split by volume (shells by area)",
    "pad_mu": "ObjectSpec.friction_mu: silicone on the object's surface, published 0.3-0.8",
    "pad_torsion_m": "(2/3) mu a, a = 5 mm pad patch (assumption)",
    "pad_roll_m": "0: the pad's rolling resistance is not modelled (a held object does not roll)",
    "table_mu": "TABLE_MU / FAMILY_TABLE_MU: published ranges per material",
    "table_torsion_m": "(2/3) mu a, a = 3 mm (assumption)",
    "table_roll_m": "Crr 0.01 x radius for balls, 0.1 mm otherwise (assumption from Crr tables)",
    "damage_force_n": "ObjectSpec.crush_force_n where given, else DAMAGE_FORCE_N (assumptions)",
    "jaw_stiffness_n_per_m": "ObjectSpec.stiffness_n_per_m (catalogue/family) where below COMPLIANT_BELOW_N_PER_M, "
                             "else None (rigid): the servo's band, not the wall, sets the squeeze",
}


@dataclass(frozen=True)
class GeomPart:
    """One MuJoCo geom of an object, in its local frame (base centre, z up)."""

    name: str
    kind: str                          # "sphere" | "cylinder" | "box" | "mesh"
    pos: tuple[float, float, float]
    size: tuple[float, ...] = ()       # MuJoCo sizes: sphere (r,), cylinder (r, half h), box half sizes
    vertices: np.ndarray | None = None  # mesh: (V, 3) in the local frame (pos is then 0)
    faces: np.ndarray | None = None     # mesh: (F, 3), None = the convex hull's
    shell: bool = False                 # a thin shell: mass by area, MuJoCo's shell inertia
    measure: float = 0.0                # volume (m^3), or area (m^2) for a shell


@dataclass(frozen=True)
class BodyPhysics:
    """What MuJoCo needs besides the shape, SI units; see PARAMETER_SOURCES."""

    mass_kg: float
    pad_mu: float
    pad_torsion_m: float
    pad_roll_m: float
    table_mu: float
    table_torsion_m: float
    table_roll_m: float
    damage_force_n: float
    jaw_stiffness_n_per_m: float | None = None   # compliance across the jaws; None: rigid


def _ring(r: float, z: float, n: int = MESH_SIDES) -> np.ndarray:
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([r * np.cos(a), r * np.sin(a), np.full(n, z)], axis=1)


def _frustum_volume(r0: float, r1: float, h: float) -> float:
    return math.pi * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)


def _revolved_shell(profile: list[tuple[float, float]], floor_ring: int | None) -> tuple[np.ndarray, np.ndarray, float]:
    """Vertices, outward faces and area of the surface of revolution of (z, r) points, open at both ends.

    floor_ring: index of the profile ring closed by a flat floor (a cup's recessed bottom), or None.
    """
    n = MESH_SIDES
    rings = [_ring(r, z) for z, r in profile]
    verts = [v for ring in rings for v in ring]
    faces = []
    area = 0.0
    for k in range(len(profile) - 1):
        (z0, r0), (z1, r1) = profile[k], profile[k + 1]
        area += math.pi * (r0 + r1) * math.hypot(r1 - r0, z1 - z0)
        for i in range(n):
            a, b = k * n + i, k * n + (i + 1) % n
            c, d = a + n, b + n
            if r1 >= r0 or z1 != z0:
                faces += [(a, b, d), (a, d, c)]
            else:
                faces += [(a, d, b), (a, c, d)]
    if floor_ring is not None:
        centre = len(verts)
        z, r = profile[floor_ring]
        verts.append(np.array([0.0, 0.0, z]))
        area += math.pi * r * r
        for i in range(n):
            faces.append((centre, floor_ring * n + i, floor_ring * n + (i + 1) % n))   # facing up, into the cup
    return np.array(verts), np.array(faces, dtype=np.int32), area


def geom_parts(spec: ObjectSpec) -> list[GeomPart]:
    """The MuJoCo geoms of `spec`, from the same profile the camera's surfaces use."""
    s = spec.shape
    if s == "sphere":
        r = spec.radius_m
        return [GeomPart("ball", "sphere", (0.0, 0.0, r), (r,), measure=4.0 / 3.0 * math.pi * r ** 3)]
    if s == "box":
        sx, sy, sz = spec.size_m
        return [GeomPart("box", "box", (0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), measure=sx * sy * sz)]
    if s == "bottle" or shapes._catalogue_bottle(spec):
        r, body, shoulder, rc = shapes.bottle_profile(spec)
        h = spec.height_m
        verts = np.vstack([_ring(r, body), _ring(rc, shoulder)])
        return [
            GeomPart("body", "cylinder", (0.0, 0.0, body / 2), (r, body / 2), measure=math.pi * r * r * body),
            GeomPart("shoulder", "mesh", (0.0, 0.0, 0.0), vertices=verts,
                     measure=_frustum_volume(r, rc, shoulder - body)),
            GeomPart("neck", "cylinder", (0.0, 0.0, (shoulder + h) / 2), (rc, (h - shoulder) / 2),
                     measure=math.pi * rc * rc * (h - shoulder)),
        ]
    if s == "cylinder":
        r, h = spec.radius_m, spec.height_m
        return [GeomPart("body", "cylinder", (0.0, 0.0, h / 2), (r, h / 2), measure=math.pi * r * r * h)]
    if s == "frustum":
        rb, rt, h = spec.bottom_radius_m, spec.radius_m, spec.height_m
        lip = shapes.CUP_LIP_WIDTH_M
        z_lip = h - lip                        # the rolled lip is about as tall as it is wide
        r_lip = rb + (rt - rb) * z_lip / h
        recess = shapes.CUP_BOTTOM_RECESS_M
        r_floor = rb + (rt - rb) * recess / h
        verts, faces, area = _revolved_shell([(0.0, rb), (recess, r_floor), (z_lip, r_lip)], floor_ring=1)
        # The camera's lip is an annulus at the rim, rt - 0.5 mm to rt + lip; here that annulus and
        # the lip's outer side down over its own height (its convex hull, for contacts, is a disc).
        lip_verts, lip_faces, _ = _revolved_shell([(h, rt - 0.0005), (h, rt + lip), (z_lip, rt + lip)], None)
        lip_area = 2 * math.pi * (rt + lip / 2) * math.pi * lip / 2   # a rolled strip of diameter `lip`
        return [
            GeomPart("wall", "mesh", (0.0, 0.0, 0.0), vertices=verts, faces=faces, shell=True, measure=area),
            GeomPart("lip", "mesh", (0.0, 0.0, 0.0), vertices=lip_verts, faces=lip_faces, shell=True,
                     measure=lip_area),
        ]
    if s == "prism":
        v = shapes.prism_vertices(spec)
        h = spec.height_m
        verts = np.vstack([np.c_[v, np.zeros(len(v))], np.c_[v, np.full(len(v), h)]])
        area = 0.5 * spec.sides * spec.radius_m ** 2 * math.sin(2 * math.pi / spec.sides)
        return [GeomPart("prism", "mesh", (0.0, 0.0, 0.0), vertices=verts, measure=area * h)]
    if s == "plate":
        r, rb, h = spec.radius_m, spec.bottom_radius_m, spec.height_m
        verts, faces, area = _revolved_shell([(0.0, rb), (h, r)], floor_ring=0)
        return [GeomPart("plate", "mesh", (0.0, 0.0, 0.0), vertices=verts, faces=faces, shell=True, measure=area)]
    raise InputError(f"no MuJoCo body for shape {s!r} of {spec.name!r}: use one of {', '.join(shapes.RESTS)}")


def damage_force_n(spec: ObjectSpec) -> float:
    """The normal force that damages `spec` (its crush force where it has one)."""
    if spec.crush_force_n is not None:
        return float(spec.crush_force_n)
    if spec.name in DAMAGE_FORCE_N:
        return DAMAGE_FORCE_N[spec.name]
    if spec.family in FAMILY_DAMAGE_FORCE_N:
        return FAMILY_DAMAGE_FORCE_N[spec.family]
    raise InputError(f"no damage force for {spec.name!r} (family {spec.family!r}): give it crush_force_n")


def physics(spec: ObjectSpec) -> BodyPhysics:
    """Mass, friction with the pads and the table, and damage force of `spec` (sources: PARAMETER_SOURCES)."""
    if spec.mass_kg <= 0:
        raise InputError(f"{spec.name} has mass {spec.mass_kg} kg: give a positive mass_kg")
    if not 0.0 < spec.friction_mu <= 2.0:
        raise InputError(f"{spec.name} has friction_mu {spec.friction_mu}: give 0 < mu <= 2 (silicone 0.3-0.8)")
    table_mu = TABLE_MU.get(spec.name, FAMILY_TABLE_MU.get(spec.family, 0.4))
    roll = BALL_CRR * spec.radius_m if spec.shape == "sphere" else RIGID_ROLL_M
    return BodyPhysics(
        mass_kg=float(spec.mass_kg),
        pad_mu=float(spec.friction_mu),
        pad_torsion_m=2.0 / 3.0 * spec.friction_mu * PAD_PATCH_RADIUS_M,
        pad_roll_m=0.0,
        table_mu=table_mu,
        table_torsion_m=2.0 / 3.0 * table_mu * TABLE_PATCH_RADIUS_M,
        table_roll_m=roll,
        damage_force_n=damage_force_n(spec),
        jaw_stiffness_n_per_m=jaw_stiffness_n_per_m(spec),
    )


def part_masses(spec: ObjectSpec, parts: list[GeomPart]) -> list[float]:
    """The object's mass split over its parts by volume (shells by area)."""
    total = sum(p.measure for p in parts)
    return [spec.mass_kg * p.measure / total for p in parts]
