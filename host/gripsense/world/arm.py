"""The Lite 6 in the MuJoCo world: its six hinge joints from the project's modified-DH table, driven along 1 ms joint setpoints within the xArm's speed and acceleration limits.

The chain (`add_arm`) is built from `arm.kinematics.LITE6_MDH`, so the MuJoCo flange is the
project's FK flange by construction (tests/world/test_world_arm.py checks it): with Craig's
convention a link is RotX(alpha) TransX(a) RotZ(offset + q) TransZ(d), and RotZ(q) commutes
with TransZ(d), so each body's fixed frame is RotX(alpha) TransX(a) RotZ(offset) TransZ(d) and
its hinge turns about the body's own z axis through its origin.

Control scheme: kinematic driving. Every millisecond the arm's joints are set to the next
setpoint and their velocities to the setpoint's finite difference, and the joints carry a very
large armature, so that within the step nothing the arm touches can move it. Why not MuJoCo
position actuators: the real controller's servo loop (harmonic drives under position control)
is stiff against anything the 0.6 kg payload can push, its tracking error is within its
+-0.5 mm repeatability, and a PD model would add gains no source gives us. The velocities are
set so that contacts see the arm move (MuJoCo's friction and a jaw dragging a held object act
on velocity; a teleported body would not carry anything).

Trajectories (`Lite6Trajectories`): joint moves are synchronised trapezoids of the largest
joint's travel (as the controller's joint moves and `arm.sim.SimulatedLite6`); straight lines
are the TCP on a line with orientation slerped, trapezoidal in path length or angle (whichever
takes longer, as `SimulatedLite6._line`), with IK at checkpoints every `arm.sim.PATH_STEP_M` /
`PATH_STEP_RAD` and a cubic spline through them in the path parameter, so joint velocities are
continuous. Every 1 ms sample is then checked: joint limits, the joint speed and acceleration
limits of the cell's [arm] section (a line that would exceed them gets a lower TCP speed or
acceleration: the controller's own choice is unknown), and the TCP and flange inside [workspace] with the
table clearances (`arm.safety.pose_violation`). A violation raises `UnsafeMotionError` in one
line, and nothing moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from gripsense.arm import kinematics, sim
from gripsense.arm.errors import UnsafeMotionError
from gripsense.arm.kinematics import (LITE6_JOINT_LIMITS_RAD, LITE6_MAX_JOINT_ACCEL_RAD_S2,
                                      LITE6_MAX_JOINT_SPEED_RAD_S, LITE6_MDH)
from gripsense.arm.pose import Pose
from gripsense.arm.profile import trapezoid_duration, trapezoid_progress
from gripsense.arm.safety import pose_violation
from gripsense.config.cell import CellConfig
from gripsense.errors import InputError

N_JOINTS = 6
JOINT_NAMES = tuple(f"lite6_j{i + 1}" for i in range(N_JOINTS))
LINK_NAMES = tuple(f"lite6_link{i + 1}" for i in range(N_JOINTS))

# Link capsule radii (m), per body (0 = the base column on the table). Assumption: the Lite 6's
# tubes look 80-100 mm across in UFactory's product pictures; no drawing is in this repository.
# Only collisions use them (a link sweeping an object or the table); the FK does not.
LINK_RADIUS_M = (0.050, 0.045, 0.040, 0.035, 0.032, 0.030)
# Total arm mass (assumption: about 7 kg, what UFactory lists for the Lite 6, not checked against a
# sheet here), shared among the links by capsule volume; MuJoCo computes each capsule's inertia.
# Under kinematic driving they do not change the motion; MuJoCo needs a mass on every moving body.
ARM_MASS_KG = 7.0
# Armature (kg m^2) on every arm joint: against it a contact's reaction is negligible within a
# step (a 0.3 kg object 0.4 m out reflects ~0.05 kg m^2, 2e-6 of it), so the arm is "position
# controlled" in the step too. Large, not infinite: the mass matrix stays well conditioned.
ARMATURE_KG_M2 = 1.0e4
# Links that can come near the table during a pick collide with it (explicit pairs); the base
# column and the shoulder stand on it.
TABLE_CONTACT_FROM_BODY = 2
# A line that would exceed a joint's speed (acceleration) limit has its TCP speed (acceleration)
# divided by the excess times this margin, then it is sampled and checked again.
_SCALE_MARGIN = 1.02
_SPLIT_SCALINGS = 6          # tries of slowing speed and acceleration each by its own excess, then uniform time scaling
_LIMIT_TOL = 1e-9


def _mdh_fixed(row) -> np.ndarray:
    """The fixed part of a modified-DH link: RotX(alpha) TransX(a) RotZ(offset) TransZ(d)."""
    offset, d, alpha, a = row
    ca, sa = math.cos(alpha), math.sin(alpha)
    ct, st = math.cos(offset), math.sin(offset)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d],
                     [0.0, 0.0, 0.0, 1.0]])


def flange_matrices(joints_rad) -> np.ndarray:
    """(N, 4, 4) flange poses in the base frame for (N, 6) joint angles: `kinematics`' FK, vectorised
    over samples (the same table and formula; tests compare the two)."""
    q = np.atleast_2d(np.asarray(joints_rad, dtype=float))
    n = q.shape[0]
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    for i, (offset, d, alpha, a) in enumerate(LITE6_MDH):
        ca, sa = math.cos(alpha), math.sin(alpha)
        ct, st = np.cos(q[:, i] + offset), np.sin(q[:, i] + offset)
        L = np.zeros((n, 4, 4))
        L[:, 0, 0], L[:, 0, 1], L[:, 0, 3] = ct, -st, a
        L[:, 1, 0], L[:, 1, 1], L[:, 1, 2], L[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
        L[:, 2, 0], L[:, 2, 1], L[:, 2, 2], L[:, 2, 3] = st * sa, ct * sa, ca, ca * d
        L[:, 3, 3] = 1.0
        T = T @ L
    return T


def _segments() -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Per body 0..5, the capsule segments (in that body's frame) that reach the next joint: along
    x by the next link's a, then along the next joint's z by its d (a capsule along the joint's
    own axis does not care about that joint's angle, so it may sit on the body before it)."""
    out = []
    for i in range(N_JOINTS):
        offset, d, alpha, a = LITE6_MDH[i]
        segs = []
        corner = np.array([a, 0.0, 0.0])
        if abs(a) > 1e-9:
            segs.append((np.zeros(3), corner))
        if abs(d) > 1e-9:
            z_next = np.array([0.0, -math.sin(alpha), math.cos(alpha)])
            segs.append((corner, corner + d * z_next))
        out.append(segs)
    return out


def add_arm(spec: mujoco.MjSpec):
    """Add the Lite 6 to `spec` (base at the origin on the table); returns (flange body, arm geom
    names, names of those geoms that collide with the table)."""
    segs = _segments()
    total = sum(math.pi * LINK_RADIUS_M[body] ** 2 * float(np.linalg.norm(b - a)) + 4.0 / 3.0 * math.pi * LINK_RADIUS_M[body] ** 3
                for body, ss in enumerate(segs) for a, b in (ss or [(np.zeros(3), np.zeros(3))]))
    names, table_names = [], []
    parent = spec.worldbody
    for body in range(N_JOINTS + 1):
        if body > 0:
            F = _mdh_fixed(LITE6_MDH[body - 1])
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, F[:3, :3].reshape(9))
            parent = parent.add_body(name=LINK_NAMES[body - 1], pos=F[:3, 3].tolist(), quat=q.tolist(), gravcomp=1.0)
            parent.add_joint(name=JOINT_NAMES[body - 1], type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0],
                             armature=ARMATURE_KG_M2)
        if body == N_JOINTS:
            parent.add_site(name="flange", pos=[0.0, 0.0, 0.0])
            break
        # a link with no length of its own (J1-J2, J4-J5 meet) is its joint housing: a sphere
        parts = segs[body] if segs[body] or body == 0 else [(np.zeros(3), np.zeros(3))]
        for k, (a, b) in enumerate(parts):
            gname = f"lite6_body{body}_{k}"
            # contype 2 / conaffinity 1: touches the objects (contype 1, conaffinity 1), not itself
            length = float(np.linalg.norm(b - a))
            r = LINK_RADIUS_M[body]
            g = parent.add_geom(name=gname, contype=2, conaffinity=1, group=1, rgba=[0.92, 0.92, 0.94, 1.0])
            if length > 0.0:
                g.type, g.fromto, g.size = mujoco.mjtGeom.mjGEOM_CAPSULE, a.tolist() + b.tolist(), [r, 0.0, 0.0]
            else:
                g.type, g.pos, g.size = mujoco.mjtGeom.mjGEOM_SPHERE, a.tolist(), [r, 0.0, 0.0]
            g.mass = ARM_MASS_KG * (math.pi * r * r * length + 4.0 / 3.0 * math.pi * r ** 3) / total
            names.append(gname)
            if body >= TABLE_CONTACT_FROM_BODY:
                table_names.append(gname)
    return parent, names, table_names


@dataclass(frozen=True)
class JointTrajectory:
    """Joint setpoints every `dt_s`: `q_rad[0]` is where it starts (at rest), `q_rad[-1]` where it
    ends (at rest). Velocities and accelerations are the setpoints' finite differences, which are
    what the world commands (`velocities()` (N-1, 6): during step k, from sample k to k+1)."""

    q_rad: np.ndarray
    dt_s: float

    @property
    def duration_s(self) -> float:
        return (len(self.q_rad) - 1) * self.dt_s

    def velocities(self) -> np.ndarray:
        return np.diff(self.q_rad, axis=0) / self.dt_s

    def accelerations(self) -> np.ndarray:
        """(N, 6): from rest into the first step, between steps, and to rest after the last."""
        v = self.velocities()
        z = np.zeros((1, self.q_rad.shape[1]))
        return np.diff(np.vstack([z, v, z]), axis=0) / self.dt_s

    def then(self, other: "JointTrajectory") -> "JointTrajectory":
        """This trajectory followed by `other`, which must start where this one ends."""
        if other.dt_s != self.dt_s or np.max(np.abs(other.q_rad[0] - self.q_rad[-1])) > 1e-9:
            raise InputError("joint trajectories: the second does not start where the first ends (or another dt)")
        return JointTrajectory(np.vstack([self.q_rad, other.q_rad[1:]]), self.dt_s)


class Lite6Trajectories:
    """1 ms joint setpoints for the Lite 6 carrying `tool` of the cell file, every sample checked.

    Limits: [arm] joint_speed_deg_s and joint_accel_deg_s2 of the cell (the configured limits,
    which the cell parser keeps within the xArm's), default TCP speed and acceleration from
    [arm] speed_m_s / accel_m_s2, the workspace and clearances from [workspace].
    """

    def __init__(self, cell: CellConfig, tool: str, dt_s: float = 0.001):
        self.cell = cell
        self.tool = cell.tool(tool)
        self.tcp = self.tool.tcp_pose()
        self.dt_s = float(dt_s)
        self.max_speed_rad_s = min(math.radians(cell.arm.joint_speed_deg_s), LITE6_MAX_JOINT_SPEED_RAD_S)
        self.max_accel_rad_s2 = min(math.radians(cell.arm.joint_accel_deg_s2), LITE6_MAX_JOINT_ACCEL_RAD_S2)

    # -- poses ------------------------------------------------------------------------------------

    def tcp_pose(self, joints_rad) -> Pose:
        return kinematics.forward_kinematics(joints_rad, self.tcp)

    def check_pose(self, tcp_pose: Pose, what: str = "target") -> None:
        """Raise UnsafeMotionError if the TCP must not go to `tcp_pose` (the cell's workspace rule)."""
        why = pose_violation(tcp_pose, tcp_pose @ self.tcp.inverse(), self.cell.workspace)
        if why:
            raise UnsafeMotionError(f"world arm: refused to move to {what} {tcp_pose!r}: {why}; "
                                    "nothing moved; pick a target inside [workspace] of the cell file")

    def ik(self, tcp_pose: Pose, seed_rad=None) -> np.ndarray:
        """Joints (rad) that put the TCP at `tcp_pose`, after the workspace check."""
        self.check_pose(tcp_pose)
        seed = np.radians(self.cell.arm.initial_joints_deg) if seed_rad is None else seed_rad
        try:
            return kinematics.inverse_kinematics(tcp_pose, self.tcp, seed_rad=seed).joints_rad
        except kinematics.UnreachableError as exc:
            raise UnsafeMotionError(f"world arm: {exc}") from None

    # -- trajectories -----------------------------------------------------------------------------

    def joint_move(self, q0, q1, speed_rad_s: float | None = None, accel_rad_s2: float | None = None) -> JointTrajectory:
        """Joint-interpolated move from q0 to q1, all joints arriving together, checked."""
        q0, q1 = _joints(q0, "start"), _joints(q1, "target")
        v = self.max_speed_rad_s if speed_rad_s is None else float(speed_rad_s)
        a = self.max_accel_rad_s2 if accel_rad_s2 is None else float(accel_rad_s2)
        if not (0.0 < v <= self.max_speed_rad_s + _LIMIT_TOL and 0.0 < a <= self.max_accel_rad_s2 + _LIMIT_TOL):
            raise UnsafeMotionError(f"world arm: joint speed {v:.3f} rad/s or acceleration {a:.3f} rad/s^2 is outside "
                                    f"(0, {self.max_speed_rad_s:.3f}] / (0, {self.max_accel_rad_s2:.3f}] of the cell's [arm]")
        self.check_pose(self.tcp_pose(q1))
        delta = q1 - q0
        travel = float(np.max(np.abs(delta)))
        duration = trapezoid_duration(travel, v, a)
        n = max(1, int(math.ceil(duration / self.dt_s - 1e-9)))
        s = np.array([trapezoid_progress(k * self.dt_s, travel, v, a) / travel if travel > 0 else 1.0
                      for k in range(n + 1)])
        s[-1] = 1.0
        traj = JointTrajectory(q0 + s[:, None] * delta, self.dt_s)
        self.check(traj)
        return traj

    def linear_move(self, q0, target: Pose, speed_m_s: float | None = None,
                    accel_m_s2: float | None = None) -> JointTrajectory:
        """The TCP on a straight line from FK(q0) to `target` (orientation slerped), checked; slowed
        down where a joint would exceed its speed or acceleration limit."""
        q0 = _joints(q0, "start")
        v = self.cell.arm.speed_m_s if speed_m_s is None else float(speed_m_s)
        a = self.cell.arm.accel_m_s2 if accel_m_s2 is None else float(accel_m_s2)
        if not (v > 0.0 and a > 0.0 and math.isfinite(v) and math.isfinite(a)):
            raise InputError(f"world arm: TCP speed {v} m/s and acceleration {a} m/s^2 must be positive")
        self.check_pose(target)
        start = self.tcp_pose(q0)
        length, angle = start.distance_to(target)
        if length < 1e-9 and angle < 1e-9:
            return JointTrajectory(q0[None, :].copy(), self.dt_s)
        # IK at checkpoints along the line, each seeded from the one before (one configuration)
        n_cp = max(2, int(math.ceil(max(length / sim.PATH_STEP_M, angle / sim.PATH_STEP_RAD))))
        s_nodes = np.linspace(0.0, 1.0, n_cp + 1)
        slerp = Slerp([0.0, 1.0], Rotation.concatenate([start.rotation, target.rotation]))
        q_nodes = [q0]
        for s in s_nodes[1:]:
            p = Pose(start.position_m + s * (target.position_m - start.position_m), slerp([s])[0])
            self.check_pose(p, what=f"target {target!r}: on the way, at {s:.0%},")
            try:
                q = kinematics.inverse_kinematics(p, self.tcp, seed_rad=q_nodes[-1], extra_seeds=0).joints_rad
            except kinematics.UnreachableError:
                raise UnsafeMotionError(f"world arm: the line to {target!r} leaves the Lite 6's reach at {s:.0%} "
                                        "of the way; nothing moved") from None
            if np.max(np.abs(q - q_nodes[-1])) > sim.MAX_JOINT_STEP_RAD:
                raise UnsafeMotionError(f"world arm: the line to {target!r} passes through a singularity at {s:.0%} "
                                        "of the way (a joint would jump); nothing moved; add a waypoint or move in joint space")
            q_nodes.append(q)
        spline = CubicSpline(s_nodes, np.array(q_nodes), axis=0)
        v0 = v
        for attempt in range(12):
            # the turn is slowed with the line: its speed and acceleration scale as the TCP's (a
            # line that is mostly a turn, timed by the turn, was never slowed before: a tool
            # turned 60 deg on the spot could not be timed at all)
            progress = self._line_progress(length, angle, v, a, sim.ROTATION_SPEED_RAD_S * v / v0,
                                           sim.ROTATION_SPEED_RAD_S * a / v0)
            traj = JointTrajectory(spline(progress), self.dt_s)
            traj.q_rad[0], traj.q_rad[-1] = q0, q_nodes[-1]
            rv, ra = self._limit_ratios(traj)
            if rv <= 1.0 and ra <= 1.0:
                self.check(traj)
                return traj
            if attempt < _SPLIT_SCALINGS:
                # Joint speed scales with the TCP speed; joint acceleration is dq/ds times the TCP's
                # acceleration plus d2q/ds2 times its speed squared: lowering each by its own excess
                # (not both by the worse one) keeps the cruise of a line whose only excess is in its
                # ramps. Repeated, since the speed term feeds the acceleration.
                if rv > 1.0:
                    v /= rv * _SCALE_MARGIN
                if ra > 1.0:
                    a /= ra * _SCALE_MARGIN
            else:
                # still over: the whole line played k times slower (speeds / k, accelerations / k^2),
                # which brings both within their limits at once
                k = max(rv, math.sqrt(ra), 1.0) * _SCALE_MARGIN
                v, a = v / k, a / (k * k)
        raise UnsafeMotionError(f"world arm: could not time the line to {target!r} within the joint limits")

    def _line_progress(self, length: float, angle: float, v: float, a: float, w: float, wa: float) -> np.ndarray:
        """Path parameter s in [0, 1] at every dt of a line: trapezoidal in length (v, a) or in angle
        (w, wa), whichever takes longer, so position and orientation arrive together (as SimulatedLite6)."""
        lin_t = trapezoid_duration(length, v, a)
        rot_t = trapezoid_duration(angle, w, wa)
        dist, sp, ac, duration = (length, v, a, lin_t) if lin_t >= rot_t else (angle, w, wa, rot_t)
        n = max(1, int(math.ceil(duration / self.dt_s - 1e-9)))
        s = np.array([trapezoid_progress(k * self.dt_s, dist, sp, ac) / dist for k in range(n + 1)])
        s[-1] = 1.0
        return s

    def _limit_ratios(self, traj: JointTrajectory) -> tuple[float, float]:
        """How far over the joint speed and acceleration limits the trajectory goes (<= 1: within)."""
        if len(traj.q_rad) < 2:
            return 0.0, 0.0
        return (float(np.max(np.abs(traj.velocities()))) / self.max_speed_rad_s,
                float(np.max(np.abs(traj.accelerations()))) / self.max_accel_rad_s2)

    def from_plan(self, plan, q0=None) -> JointTrajectory:
        """The whole pick plan (`motion.plan_pick`) as one trajectory: joint steps as joint moves,
        linear and until-seal steps as straight lines at the step's speed, a two-speed step as its
        sub-moves (`motion.planner.step_moves`; an until-seal step runs to its deepest point:
        stopping at the seal is for whoever follows it)."""
        from gripsense.motion.planner import step_moves
        q = np.asarray(plan.steps[0].joints_rad, float) if q0 is None else _joints(q0, "start")
        traj = JointTrajectory(q[None, :].copy(), self.dt_s)
        for prev, step in zip([plan.steps[0]] + plan.steps, plan.steps):
            if step.motion == "joint":
                traj = traj.then(self.joint_move(traj.q_rad[-1], step.joints_rad))
                continue
            for pose, speed in step_moves(prev.pose, step):
                traj = traj.then(self.linear_move(traj.q_rad[-1], pose, speed))
        return traj

    def check(self, traj: JointTrajectory) -> None:
        """Raise UnsafeMotionError unless every sample is within the joint limits, the joint speed
        and acceleration limits and the workspace (TCP and flange, with the table clearances)."""
        q = traj.q_rad
        lo, hi = LITE6_JOINT_LIMITS_RAD[:, 0], LITE6_JOINT_LIMITS_RAD[:, 1]
        bad = np.flatnonzero(np.any((q < lo) | (q > hi), axis=1))
        if bad.size:
            k = int(bad[0])
            raise UnsafeMotionError(f"world arm: refused trajectory: at t = {k * traj.dt_s:.3f} s "
                                    f"{'; '.join(kinematics.joint_limit_violations(q[k]))}; nothing moved")
        if len(q) > 1:
            for what, values, limit, unit in (("speed", traj.velocities(), self.max_speed_rad_s, "rad/s"),
                                              ("acceleration", traj.accelerations(), self.max_accel_rad_s2, "rad/s^2")):
                over = np.abs(values) > limit * (1.0 + 1e-6)
                if over.any():
                    k, j = map(int, np.argwhere(over)[0])
                    raise UnsafeMotionError(f"world arm: refused trajectory: J{j + 1} {what} {abs(values[k, j]):.3f} {unit} "
                                            f"at t = {k * traj.dt_s:.3f} s exceeds the cell's limit {limit:.3f} {unit}; nothing moved")
        F = flange_matrices(q)
        flange_p = F[:, :3, 3]
        tcp_p = F[:, :3, :3] @ self.tcp.position_m + flange_p
        ws = self.cell.workspace
        box_lo = np.array([ws.x_m[0], ws.y_m[0], ws.z_m[0]]) - 1e-9
        box_hi = np.array([ws.x_m[1], ws.y_m[1], ws.z_m[1]]) + 1e-9
        outside = (np.any((tcp_p < box_lo) | (tcp_p > box_hi), axis=1) | np.any((flange_p < box_lo) | (flange_p > box_hi), axis=1)
                   | (tcp_p[:, 2] < ws.table_clearance_m - 1e-9) | (flange_p[:, 2] < ws.flange_clearance_m - 1e-9))
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            flange = Pose.from_matrix(F[k])
            tcp = flange @ self.tcp
            why = pose_violation(tcp, flange, ws)
            raise UnsafeMotionError(f"world arm: refused trajectory: at t = {k * traj.dt_s:.3f} s the commanded TCP "
                                    f"{tcp!r} is unsafe: {why}; nothing moved")


def _joints(q, what: str) -> np.ndarray:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (N_JOINTS,) or not np.all(np.isfinite(arr)):
        raise InputError(f"world arm: {what} joints: expected 6 finite angles in rad, got {q!r}")
    return arr


class ArmDrive:
    """Drives the MuJoCo chain along a `JointTrajectory`, one setpoint per `step(data)`, then holds."""

    def __init__(self, model: mujoco.MjModel, planner: Lite6Trajectories, q0):
        if abs(model.opt.timestep - planner.dt_s) > 1e-12:
            raise InputError(f"world arm: the trajectory dt {planner.dt_s} s is not the scene's timestep {model.opt.timestep} s")
        self.planner = planner
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jid])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jid])
        self.flange_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, LINK_NAMES[-1])
        self.q_cmd = _joints(q0, "initial").copy()
        self._traj: JointTrajectory | None = None
        self._v: np.ndarray | None = None
        self._k = 0

    @property
    def moving(self) -> bool:
        return self._traj is not None

    def set(self, data: mujoco.MjData, q) -> None:
        """Put the arm at rest at `q` (before a trial, or to teleport in a test)."""
        self.q_cmd = _joints(q, "set").copy()
        data.qpos[self.qpos_adr] = self.q_cmd
        data.qvel[self.dof_adr] = 0.0

    def follow(self, traj: JointTrajectory) -> float:
        if np.max(np.abs(traj.q_rad[0] - self.q_cmd)) > 1e-6:
            raise InputError("world arm: the trajectory does not start where the arm is "
                             f"({np.degrees(traj.q_rad[0]).round(2).tolist()} vs {np.degrees(self.q_cmd).round(2).tolist()} deg)")
        self.planner.check(traj)          # a hand-made trajectory passes the same checks
        if len(traj.q_rad) > 1:
            self._traj, self._v, self._k = traj, traj.velocities(), 0
        return traj.duration_s

    def stop(self) -> None:
        """Hold at the setpoint the joints are moving to now (the controller's stop on a slow move:
        the vacuum approach at 0.01 m/s stops within a millisecond's travel, 10 um)."""
        self._traj = self._v = None

    def step(self, data: mujoco.MjData) -> None:
        """Before mj_step: the joints at this millisecond's setpoint, moving towards the next."""
        if self._traj is None:
            data.qpos[self.qpos_adr] = self.q_cmd
            data.qvel[self.dof_adr] = 0.0
            return
        k = self._k
        data.qpos[self.qpos_adr] = self._traj.q_rad[k]
        data.qvel[self.dof_adr] = self._v[k]
        self._k = k + 1
        self.q_cmd = self._traj.q_rad[k + 1]
        if self._k >= len(self._v):
            self._traj = self._v = None
