"""Simulation truth for a pick: what the jaws or the cup really meet, given the object's true pose.

Perception and the grasp network only see the rendered frame; this module alone knows where the
object is. It turns the planned grasp into the emulator's physics (`gripsense.emulator.physics
.World`): which width the jaws close on, how far off the pads' centre the object sits, at what
height the pads grip, whether the cup lands on a flat face. The physics is vertical (lift,
slide, drop); horizontal transfer is carried as time spent holding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gripsense.arm.pose import Pose
from gripsense.camera.synthetic import Placement
from gripsense.emulator import actuator
from gripsense.emulator.physics import PAD_HEIGHT_M, World
from gripsense.objects import ObjectSpec

CUP_RADIUS_M = 0.0085            # the paper's 1.7 cm suction cup
PAD_HALF_WIDTH_M = 0.015         # pads are 30 mm wide (emulator physics)
MAX_TILT_RAD = math.radians(20)  # beyond this the pads would not close square on an upright object
FACE_TILT_RAD = math.radians(12) # the cup's lip seals on a face within this of its axis


@dataclass
class JawContact:
    """How the planned parallel grasp meets the object."""

    present: bool                # the object is between the open jaws at pad height
    width_m: float               # the object's extent along the closing axis
    offset_u_m: float            # off the pads' centre along the pad width
    offset_closing_m: float      # off the jaws' centre along the closing axis (the jaws centre it)
    grasp_height_m: float        # pad centre above the object's base
    tilt_rad: float              # tool axis from vertical
    reason: str = ""

    def to_dict(self) -> dict:
        return {k: (round(v, 5) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def _object_frame(placement: Placement, point_m) -> np.ndarray:
    T = placement.T_base_object
    return T[:3, :3].T @ (np.asarray(point_m, float) - T[:3, 3])


def jaw_contact(spec: ObjectSpec, placement: Placement, grasp: Pose) -> JawContact:
    """Where the closing jaws (TCP at the pads' centre, y the closing axis) meet the object."""
    R_obj = placement.T_base_object[:3, :3]
    p = _object_frame(placement, grasp.position_m)
    closing = R_obj.T @ grasp.axis(1)
    pad_u = R_obj.T @ grasp.axis(0)
    tilt = float(math.acos(np.clip(-grasp.axis(2)[2], -1.0, 1.0)))
    c = np.array([closing[0], closing[1]])
    c = c / (np.linalg.norm(c) or 1.0)
    u = np.array([pad_u[0], pad_u[1]])
    u = u / (np.linalg.norm(u) or 1.0)
    offset_closing = float(p[:2] @ c)
    offset_u = float(p[:2] @ u)
    if spec.shape == "box":
        sx, sy, sz = spec.size_m
        theta = math.atan2(c[0], c[1])          # closing axis from the object's y axis
        width = abs(sy * math.cos(theta)) + abs(sx * math.sin(theta))
        along_u = abs(sy * math.sin(theta)) + abs(sx * math.cos(theta))
        off_pad = abs(offset_u) > along_u / 2 + PAD_HALF_WIDTH_M
    else:
        r = spec.radius_m
        width = 2 * math.sqrt(max(r * r - offset_u * offset_u, 0.0))
        off_pad = abs(offset_u) >= r
    contact = JawContact(True, width, offset_u, offset_closing, float(p[2]), tilt)
    open_half = actuator.OPEN_GAP_M / 2
    if tilt > MAX_TILT_RAD:
        contact.present, contact.reason = False, f"grasp tilted {math.degrees(tilt):.0f}° from vertical"
    elif off_pad or width <= 0.0:
        contact.present, contact.reason = False, f"object {abs(offset_u) * 100:.1f} cm beside the pads"
    elif abs(offset_closing) + width / 2 > open_half - 0.002:
        contact.present, contact.reason = False, "a jaw lands on the object instead of beside it"
    elif p[2] - PAD_HEIGHT_M / 2 > spec.top_height_m:
        contact.present, contact.reason = False, "pads above the object"
    elif p[2] + PAD_HEIGHT_M / 2 < 0.0:
        contact.present, contact.reason = False, "pads below the table"
    return contact


def jaw_world(spec: ObjectSpec, contact: JawContact, mass_kg: float, mu: float, seed: int) -> World:
    """The emulator's physics for this grasp: the object as the jaws see it."""
    if spec.shape == "box":
        seen = replace(spec, size_m=(spec.size_m[0], contact.width_m, spec.size_m[2]))
    elif spec.shape == "frustum":
        k = contact.width_m / (2 * spec.radius_m)
        seen = replace(spec, radius_m=spec.radius_m * k, bottom_radius_m=spec.bottom_radius_m * k)
    else:
        # A sphere or cylinder gripped off its axis presents a chord: model it as a narrower body.
        seen = replace(spec, radius_m=contact.width_m / 2)
        if spec.shape == "sphere":
            seen = replace(seen, radius_m=spec.radius_m)   # the sphere's height profile stays; width_at uses r
    return World(seen, mu=mu, mass_kg=mass_kg, seed=seed,
                 offset_u_m=float(np.clip(contact.offset_u_m, -PAD_HALF_WIDTH_M, PAD_HALF_WIDTH_M)),
                 grasp_height_m=contact.grasp_height_m, present=contact.present)


def cup_contact(spec: ObjectSpec, placement: Placement, tcp: Pose) -> tuple[bool, bool]:
    """(touching, on_face): is the cup's lip at the object's surface, and fully on a flat face?"""
    p = _object_frame(placement, tcp.position_m)
    axis = placement.T_base_object[:3, :3].T @ tcp.axis(2)      # approach direction, object frame
    square = math.acos(np.clip(-axis[2], -1.0, 1.0)) <= FACE_TILT_RAD
    top = spec.top_height_m
    if spec.shape == "sphere":
        d = np.linalg.norm(p - np.array([0.0, 0.0, spec.radius_m]))
        return bool(d <= spec.radius_m + 0.001), False
    if p[2] > top + 0.001:
        return False, False
    if spec.shape == "box":
        hx, hy = spec.size_m[0] / 2, spec.size_m[1] / 2
        touching = abs(p[0]) <= hx and abs(p[1]) <= hy
        on_face = abs(p[0]) <= hx - CUP_RADIUS_M and abs(p[1]) <= hy - CUP_RADIUS_M and square
        return bool(touching), bool(touching and on_face)
    radial = math.hypot(p[0], p[1])
    touching = radial <= spec.radius_m
    on_face = spec.shape == "cylinder" and radial <= spec.radius_m - CUP_RADIUS_M and square
    return bool(touching), bool(touching and on_face)
