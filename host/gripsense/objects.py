"""The five objects of the paper (ball, bottle, paper cup, box, wooden block): geometry and physics.

One catalogue shared by the synthetic camera, the grasp annotator and the gripper physics, so
that every part of gripsense simulates the same objects. Values are nominal; experiments draw
randomised variants around them. Sources: typical retail items measured by hand (sizes,
masses), published friction coefficients of silicone rubber on plastic, paper, wood and
cardboard (0.3-0.8), and stated assumptions where marked.
"""

from __future__ import annotations

from dataclasses import dataclass, asdict

from gripsense.errors import InputError

# Shapes the renderers understand (the physics knows the first four). Every object's local frame
# has its origin at the centre of its base, z up. bottle, prism and plate come from the
# parametric family (`gripsense.family`); the catalogue's bottle is a cylinder.
SHAPES = ("sphere", "cylinder", "frustum", "box", "bottle", "prism", "plate")


@dataclass(frozen=True)
class ObjectSpec:
    """One object, in SI units. Dimensions depend on `shape`:

    sphere: radius_m. cylinder: radius_m, height_m. frustum (cup, open top):
    radius_m (top rim), bottom_radius_m, height_m. box: size_m = (x, y, z).
    bottle: radius_m (body), height_m (to the cap's top), neck_radius_m (neck and cap),
    neck_height_m, shoulder_height_m (the cone from body to neck). prism: a regular `sides`-gon
    of circumradius radius_m (first vertex on +x), height_m. plate: radius_m (rim),
    bottom_radius_m (the flat centre and the foot), height_m (the rim's top).
    `family` names the parametric family an object was drawn from ("" for the catalogue).
    """

    name: str
    shape: str
    mass_kg: float
    friction_mu: float          # silicone pad on the object's surface
    stiffness_n_per_m: float    # contact stiffness across the jaws (object compliance)
    crush_force_n: float | None  # total normal force that damages it; None = not damageable here
    colour_rgb: tuple[int, int, int]
    radius_m: float = 0.0
    bottom_radius_m: float = 0.0
    height_m: float = 0.0
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    neck_radius_m: float = 0.0
    neck_height_m: float = 0.0
    shoulder_height_m: float = 0.0
    sides: int = 0
    family: str = ""

    @property
    def top_height_m(self) -> float:
        """Height of the object's highest point above the table."""
        return 2 * self.radius_m if self.shape == "sphere" else (
            self.size_m[2] if self.shape == "box" else self.height_m)

    def to_dict(self) -> dict:
        return asdict(self)


OBJECTS: dict[str, ObjectSpec] = {
    spec.name: spec
    for spec in (
        # A tennis-ball-sized rubber ball: felt/rubber on silicone grips well but the curved
        # surface leaves no flat face for the 1.7 cm suction cup.
        ObjectSpec("ball", "sphere", mass_kg=0.058, friction_mu=0.6, stiffness_n_per_m=8000.0,
                   crush_force_n=None, colour_rgb=(214, 222, 40), radius_m=0.034),
        # A 500 mL PET bottle, partly filled (assumption: 300 g); smooth and the heaviest item,
        # the case the paper's compensation is designed for.
        ObjectSpec("bottle", "cylinder", mass_kg=0.30, friction_mu=0.35, stiffness_n_per_m=3000.0,
                   crush_force_n=None, colour_rgb=(90, 160, 230), radius_m=0.032, height_m=0.21),
        # A 240 mL paper cup, empty: light, compliant, and crushed by a few newtons (assumption
        # from squeezing tests reported for single-wall cups: 3-5 N across the wall).
        ObjectSpec("paper_cup", "frustum", mass_kg=0.012, friction_mu=0.5, stiffness_n_per_m=600.0,
                   crush_force_n=4.0, colour_rgb=(240, 240, 235), radius_m=0.040,
                   bottom_radius_m=0.027, height_m=0.095),
        # A cardboard box: large flat top, the paper's vacuum example (8.68 cm inscribed circle).
        ObjectSpec("box", "box", mass_kg=0.15, friction_mu=0.5, stiffness_n_per_m=20000.0,
                   crush_force_n=None, colour_rgb=(180, 130, 80), size_m=(0.12, 0.09, 0.06)),
        # A pine block (density about 500 kg/m3): rigid, flat 5 cm faces, vacuum-suitable.
        ObjectSpec("wooden_block", "box", mass_kg=0.125, friction_mu=0.45, stiffness_n_per_m=50000.0,
                   crush_force_n=None, colour_rgb=(200, 160, 110), size_m=(0.05, 0.05, 0.10)),
    )
}


def get_object(name: str) -> ObjectSpec:
    """The catalogue entry for `name`; a clear error lists the valid names."""
    key = name.strip().lower().replace("-", "_").replace(" ", "_")
    if key == "cup":
        key = "paper_cup"
    try:
        return OBJECTS[key]
    except KeyError:
        raise InputError(f"unknown object {name!r}: choose one of {', '.join(OBJECTS)}") from None
