"""The MuJoCo scene, generated in code (mujoco.MjSpec): table, objects, and a gripper carriage moved in 3-D through a mocap weld (or carried by the Lite 6's flange).

Frames: the base frame is the table's, z up, the table top at z = 0 as the cell file says (on a
bench with a table-height error, `build_spec(table_z_m=...)`, the real top stands that much off it). The carriage's frame is the
tool's TCP frame as the cell file defines it: z the approach axis (down when the tool points
down), the jaws close along y, the pads' width along x. Its origin is the centre between the
pads (parallel tool) or the centre of the cup's rim (vacuum tool). A mocap body carries the
commanded TCP pose; the carriage (a free body, gravity-compensated, as the arm carries it)
follows it through a stiff weld, so that it has real velocities and drags a held object by
friction (a mocap body itself moves without velocity, and MuJoCo's friction acts on velocity).

Contacts: objects collide with each other by the default rule; everything they touch on the
gripper and the table is an explicit contact pair with its own friction and softness (pads:
the object's pad friction, silicone solref/solimp from `gripper`; table: the object's table
friction; finger tips and palm: FINGER_MU; the cup's lip: LIP_MU, 1 mm soft). Objects are in
geom group 3, which the vacuum cup's rays see; nothing else is.

Options: timestep 1 ms (the firmware's sample period), implicitfast integration, elliptic
friction cones with impratio 10 (MuJoCo's soft contacts let a sticking contact creep; a higher
impratio makes friction stiffer than the normal constraint, so a grip at 1.25 x the Coulomb
limit holds instead of creeping down), one thread: deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.errors import InputError
from gripsense.world import arm, bodies, gripper, vacuum

TIMESTEP_S = 0.001
IMPRATIO = 10.0
TOOLS = ("parallel", "vacuum")
# Tool masses: the cell file's [tools.*] mass_kg (nominal). They only matter for how the weld
# tracks (the carriage is gravity-compensated), not for the grip.
TOOL_MASS_KG = {"parallel": 0.30, "vacuum": 0.15}
PALM_Z_M = -0.150                     # palm underside above the pads' centre: the cell's 175 mm TCP
                                      # offset less ~25 mm of servo and mount (assumption)
WELD_SOLREF = (0.004, 1.0)            # stiff, critically damped tracking of the commanded pose
TABLE_HALF_M = 1.0
OBJECT_GROUP = vacuum.OBJECT_GROUP


@dataclass
class SceneObject:
    """An object in the scene: its placement (one description with the camera) and its physics."""

    placement: Placement
    name: str
    physics: bodies.BodyPhysics
    geom_names: list[str] = field(default_factory=list)


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).reshape(9))
    return q


def _add_object(spec: mujoco.MjSpec, obj: SceneObject, table_z_m: float = 0.0) -> None:
    pl = obj.placement
    T = pl.T_base_object
    pos = T[:3, 3].tolist()
    if table_z_m:
        pos[2] += table_z_m                 # it rests on the real table, not where the cell file says
    body = spec.worldbody.add_body(name=obj.name, pos=pos, quat=_quat_from_matrix(T[:3, :3]).tolist())
    body.add_freejoint(name=f"{obj.name}_free")
    parts = bodies.geom_parts(pl.spec)
    masses = bodies.part_masses(pl.spec, parts)
    rgba = [c / 255.0 for c in pl.spec.colour_rgb] + [1.0]
    for part, mass in zip(parts, masses):
        gname = f"{obj.name}_{part.name}"
        g = body.add_geom(name=gname, pos=list(part.pos), rgba=rgba, group=OBJECT_GROUP, contype=1, conaffinity=1)
        g.mass = mass
        g.friction = [obj.physics.table_mu, obj.physics.table_torsion_m, obj.physics.table_roll_m]
        if part.shell and part.kind != "mesh":          # a mesh's inertia type is set on the mesh
            g.typeinertia = mujoco.mjtGeomInertia.mjINERTIA_SHELL
        if part.kind == "mesh":
            mesh = spec.add_mesh(name=f"{gname}_mesh")
            mesh.uservert = part.vertices.reshape(-1).tolist()
            if part.faces is not None:
                mesh.userface = part.faces.reshape(-1).tolist()
            mesh.inertia = (mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL if part.shell
                            else mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX)
            g.type = mujoco.mjtGeom.mjGEOM_MESH
            g.meshname = mesh.name
        else:
            g.type = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                      "box": mujoco.mjtGeom.mjGEOM_BOX}[part.kind]
            g.size = list(part.size) + [0.0] * (3 - len(part.size))
        obj.geom_names.append(gname)


def _box(body, name: str, centre, half, rgba=(0.6, 0.6, 0.65, 1.0)):
    return body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(centre), size=list(half),
                         rgba=list(rgba), contype=0, conaffinity=0, group=1)


def _add_parallel(spec: mujoco.MjSpec, carriage, jaw_stiffness_n_per_m: float | None = None) -> dict[str, list[str]]:
    """The two jaws. `jaw_stiffness_n_per_m` (the target's compliance across the jaws, None: rigid):
    each finger with its pad rides on a spring of 2 k on its jaw's slider (`gripper`, two in series)."""
    pad_h = gripper.PAD_HALF_HEIGHT_M
    half_w = gripper.PAD_WIDTH_M / 2
    tip_z = pad_h + gripper.TIP_BELOW_PAD_M
    finger_top = PALM_Z_M
    names = {"pads": [], "fingers": [], "palm": [], "mounts": []}
    _box(carriage, "palm", (0.0, 0.0, PALM_Z_M - 0.005), (0.025, 0.065, 0.005))
    names["palm"].append("palm")
    finger_mass = gripper.JAW_MASS_KG - 0.005
    for side, sign in (("l", 1.0), ("r", -1.0)):
        jaw = carriage.add_body(name=f"jaw_{side}", gravcomp=1.0)
        jaw.add_joint(name=f"jaw_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, -sign, 0.0],
                      range=[0.0, gripper.MAX_TRAVEL_M], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                      armature=gripper.JAW_ARMATURE_KG)
        holder = jaw
        if jaw_stiffness_n_per_m is not None:
            finger_mass = gripper.JAW_MASS_KG - 0.005 - gripper.SLIDER_MASS_KG
            jaw.mass = gripper.SLIDER_MASS_KG
            jaw.inertia = [1e-6, 1e-6, 1e-6]
            jaw.explicitinertial = True
            holder = jaw.add_body(name=f"mount_{side}", gravcomp=1.0)
            k_s = 2.0 * jaw_stiffness_n_per_m                      # two springs in series: k across
            moving = 0.005 + finger_mass
            # positive: the pad pushed back outward (away from the object), the spring compressed
            holder.add_joint(name=f"mount_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, sign, 0.0],
                             stiffness=k_s, springref=0.0,
                             damping=2.0 * gripper.MOUNT_DAMPING_RATIO * (k_s * moving) ** 0.5)
            names["mounts"].append(f"mount_{side}")
        y_pad = sign * (gripper.OPEN_HALF_GAP_M + gripper.PAD_THICKNESS_M / 2)
        pad = _box(holder, f"pad_{side}", (0.0, y_pad, 0.0), (half_w, gripper.PAD_THICKNESS_M / 2, pad_h),
                   rgba=(0.9, 0.3, 0.3, 1.0))
        pad.mass = 0.005
        y_f = sign * (gripper.OPEN_HALF_GAP_M + gripper.PAD_THICKNESS_M + gripper.FINGER_THICKNESS_M / 2)
        finger = _box(holder, f"finger_{side}", (0.0, y_f, (tip_z + finger_top) / 2),
                      (half_w, gripper.FINGER_THICKNESS_M / 2, (tip_z - finger_top) / 2))
        finger.mass = finger_mass
        jaw.add_site(name=f"pad_{side}", pos=[0.0, sign * gripper.OPEN_HALF_GAP_M, 0.0])
        names["pads"].append(f"pad_{side}")
        names["fingers"].append(f"finger_{side}")
    eq = spec.add_equality(name="linkage", type=mujoco.mjtEq.mjEQ_JOINT, name1="jaw_l", name2="jaw_r",
                           objtype=mujoco.mjtObj.mjOBJ_JOINT)
    eq.data = [0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * (len(eq.data) - 5)     # jaw_l = jaw_r
    return names


def _add_vacuum(carriage) -> dict[str, list[str]]:
    cup = carriage.add_geom(name="cup", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                            pos=[0.0, 0.0, -vacuum.CUP_HEIGHT_M / 2], size=[vacuum.CUP_RADIUS_M, vacuum.CUP_HEIGHT_M / 2, 0],
                            rgba=[0.2, 0.2, 0.2, 1.0], contype=0, conaffinity=0, group=1)
    cup.mass = 0.01
    holder = carriage.add_geom(name="holder", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                               pos=[0.0, 0.0, -0.06], size=[0.012, 0.048 - vacuum.CUP_HEIGHT_M / 2, 0],
                               rgba=[0.6, 0.6, 0.65, 1.0], contype=0, conaffinity=0, group=1)
    holder.mass = 0.05
    carriage.add_site(name="cup_rim", pos=[0.0, 0.0, 0.0])
    return {"pads": [], "fingers": [], "palm": ["holder"], "cup": ["cup"]}


def build_spec(objects: list[SceneObject], tool: str, tcp_pos, tcp_R, arm_tcp=None,
               table_z_m: float = 0.0) -> tuple[mujoco.MjSpec, dict]:
    """The MjSpec of the scene, and the names of the gripper geoms by role.

    `table_z_m`: the real table top's height in the base frame (the bench's table-height error,
    `bench_errors.true_table_z_m`); the table plane and every object's placement are raised by it,
    so the camera (which ray-casts these geoms) and the physics see one table. The arm's base
    and the carriage stay where the cell file puts them.

    `arm_tcp` (an `arm.pose.Pose`, the tool's TCP in the flange frame, from the cell file): the
    Lite 6 stands at the origin (`world.arm.add_arm`) and the carriage is fixed to its flange at
    that offset, instead of the mocap weld (`tcp_pos`, `tcp_R` are then unused: the arm's joints
    place it). names["arm"] lists the arm's link geoms."""
    if tool not in TOOLS:
        raise InputError(f"unknown tool {tool!r}: use one of {', '.join(TOOLS)}")
    spec = mujoco.MjSpec()
    spec.modelname = "gripsense_world"
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    table = spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                    size=[TABLE_HALF_M, TABLE_HALF_M, 0.01],
                                    rgba=[0.8, 0.75, 0.65, 1.0], contype=0, conaffinity=0, group=0)
    if table_z_m:
        table.pos = [0.0, 0.0, float(table_z_m)]
    for obj in objects:
        _add_object(spec, obj, table_z_m)
    arm_names, arm_table = [], []
    if arm_tcp is None:
        q = _quat_from_matrix(tcp_R).tolist()
        spec.worldbody.add_body(name="tcp_target", mocap=True, pos=list(tcp_pos), quat=q)
        carriage = spec.worldbody.add_body(name="carriage", pos=list(tcp_pos), quat=q, gravcomp=1.0)
        carriage.add_freejoint(name="carriage_free")
    else:
        flange, arm_names, arm_table = arm.add_arm(spec)
        carriage = flange.add_body(name="carriage", pos=arm_tcp.position_m.tolist(),
                                   quat=arm_tcp.quaternion_wxyz().tolist(), gravcomp=1.0)
    carriage.add_site(name="tcp", pos=[0.0, 0.0, 0.0])
    # the target's compliance across the jaws (a scene grips its target; others are felt through it too)
    k_jaw = objects[0].physics.jaw_stiffness_n_per_m if objects else None
    names = _add_parallel(spec, carriage, k_jaw) if tool == "parallel" else _add_vacuum(carriage)
    # the carriage's own mass: the tool's, less what the jaws and cup carry, as a block at the palm
    inner = carriage.add_geom(name="tool_mass", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.0, 0.0, PALM_Z_M - 0.02],
                              size=[0.02, 0.02, 0.015], contype=0, conaffinity=0, group=1, rgba=[0.3, 0.3, 0.3, 1.0])
    inner.mass = TOOL_MASS_KG[tool] - (2 * gripper.JAW_MASS_KG if tool == "parallel" else 0.06)
    if arm_tcp is None:
        weld = spec.add_equality(name="arm", type=mujoco.mjtEq.mjEQ_WELD, name1="carriage", name2="tcp_target",
                                 objtype=mujoco.mjtObj.mjOBJ_BODY)
        weld.data = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1] + [0.0] * (len(weld.data) - 11)
        weld.solref = list(WELD_SOLREF)
    _add_pairs(spec, objects, names)
    for g in arm_table:                     # a link that comes down onto the table is seen there
        _pair(spec, "table", g, 3, [0.3, 0.3, 0.0, 0.0, 0.0])
    names["arm"] = arm_names
    return spec, names


def _pair(spec, g1: str, g2: str, condim: int, friction, solref=None, solimp=None) -> None:
    p = spec.add_pair(geomname1=g1, geomname2=g2, condim=condim)
    p.friction = list(friction)
    if solref is not None:
        p.solref = list(solref)
    if solimp is not None:
        p.solimp = list(solimp)


def _add_pairs(spec, objects: list[SceneObject], names: dict) -> None:
    gripper_geoms = names["pads"] + names["fingers"] + names["palm"] + names.get("cup", [])
    for g in gripper_geoms:
        _pair(spec, "table", g, 3, [0.3, 0.3, 0.0, 0.0, 0.0])   # a tool pressed on the table stops there
    for obj in objects:
        ph = obj.physics
        for g in obj.geom_names:
            _pair(spec, "table", g, 6, [ph.table_mu, ph.table_mu, ph.table_torsion_m, ph.table_roll_m, ph.table_roll_m])
            for pad in names["pads"]:
                _pair(spec, pad, g, 4, [ph.pad_mu, ph.pad_mu, ph.pad_torsion_m, 0.0, 0.0],
                      gripper.PAD_SOLREF, gripper.PAD_SOLIMP)
            for other in names["fingers"] + names["palm"]:
                _pair(spec, other, g, 3, [gripper.FINGER_MU, gripper.FINGER_MU, 0.0, 0.0, 0.0],
                      gripper.FINGER_SOLREF, gripper.FINGER_SOLIMP)
            for cup in names.get("cup", []):
                _pair(spec, cup, g, 4, [vacuum.LIP_MU, vacuum.LIP_MU, 2.0 / 3.0 * vacuum.LIP_MU * vacuum.CUP_RADIUS_M,
                                        0.0, 0.0], (0.005, 1.0), (0.95, 0.99, vacuum.LIP_COMPLIANCE_M, 0.5, 2.0))
