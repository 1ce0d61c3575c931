"""Lite 6 kinematics: forward kinematics from the modified DH table, numerical IK within joint limits.

Source of the table: UFactory's "kinematic and dynamic parameters" page for the Lite 6
(modified DH, Craig's convention: each link is RotX(alpha) TransX(a) RotZ(theta + offset)
TransZ(d)). At zero joints the flange is at (87, 0, 154.2) mm pointing down, as the SDK reports.
The real controller runs its own kinematics; this model serves the simulated arm and the
planner's reachability checks before anything moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from gripsense.arm.pose import Pose
from gripsense.errors import InputError

# theta offset (rad), d (m), alpha (rad), a (m) per joint.
LITE6_MDH = np.array([
    [0.0, 0.2433, 0.0, 0.0],
    [-np.pi / 2, 0.0, -np.pi / 2, 0.0],
    [-np.pi / 2, 0.0, np.pi, 0.200],
    [0.0, 0.2276, np.pi / 2, 0.087],
    [0.0, 0.0, np.pi / 2, 0.0],
    [0.0, 0.0615, -np.pi / 2, 0.0],
])

# Joint limits (rad), from the Lite 6 user manual: J1, J4, J6 ±360°, J2 ±150°, J3 -3.5°..300°, J5 ±124°.
LITE6_JOINT_LIMITS_RAD = np.radians(np.array([
    [-360.0, 360.0],
    [-150.0, 150.0],
    [-3.5, 300.0],
    [-360.0, 360.0],
    [-124.0, 124.0],
    [-360.0, 360.0],
]))

# The xArm's own ceilings on joint motion: 180 deg/s per joint (Lite 6 spec sheet: max joint
# speed 180 deg/s) and 1145 deg/s^2 (20 rad/s^2, the bound config/cell.py accepts for
# joint_accel_deg_s2, the xArm's joint acceleration ceiling). The cell file's [arm]
# joint_speed_deg_s / joint_accel_deg_s2 are what a move uses, at most these.
LITE6_MAX_JOINT_SPEED_RAD_S = np.radians(180.0)
LITE6_MAX_JOINT_ACCEL_RAD_S2 = np.radians(1145.0)

# A comfortable, non-singular configuration above the pick area: the default IK seed.
LITE6_READY_JOINTS_RAD = np.radians([0.0, 15.0, 60.0, 0.0, 45.0, 0.0])


class UnreachableError(InputError):
    """No joint configuration within the limits reaches the pose."""


@dataclass(frozen=True)
class IKResult:
    joints_rad: np.ndarray
    position_error_m: float
    rotation_error_rad: float


def _link_transforms(joints_rad: np.ndarray) -> list[np.ndarray]:
    """Frames 0..6 of the base: [T_base_1, T_base_2, ..., T_base_flange]."""
    frames = []
    t = np.eye(4)
    for (offset, d, alpha, a), q in zip(LITE6_MDH, joints_rad):
        ca, sa = np.cos(alpha), np.sin(alpha)
        ct, st = np.cos(q + offset), np.sin(q + offset)
        # RotX(alpha) TransX(a) RotZ(theta) TransZ(d), multiplied out.
        link = np.array([
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ])
        t = t @ link
        frames.append(t)
    return frames


def _check_joints(joints_rad) -> np.ndarray:
    q = np.asarray(joints_rad, dtype=float).reshape(-1)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise InputError(f"joint angles: expected 6 finite values in rad, got {joints_rad!r}")
    return q


def forward_kinematics(joints_rad, tcp: Pose | None = None) -> Pose:
    """Pose of the flange (or of the TCP `tcp`, given in the flange frame) in the base frame."""
    q = _check_joints(joints_rad)
    flange = Pose.from_matrix(_link_transforms(q)[-1])
    return flange if tcp is None else flange @ tcp


def joints_within_limits(joints_rad, margin_rad: float = 0.0) -> bool:
    q = _check_joints(joints_rad)
    lo, hi = LITE6_JOINT_LIMITS_RAD[:, 0] + margin_rad, LITE6_JOINT_LIMITS_RAD[:, 1] - margin_rad
    return bool(np.all(q >= lo) and np.all(q <= hi))


def joint_limit_violations(joints_rad) -> list[str]:
    """Human-readable list of the joints outside their limits (empty when all are inside)."""
    q = _check_joints(joints_rad)
    out = []
    for i, (v, (lo, hi)) in enumerate(zip(q, LITE6_JOINT_LIMITS_RAD)):
        if not lo <= v <= hi:
            out.append(f"J{i + 1} {np.degrees(v):.1f} deg outside [{np.degrees(lo):.1f}, {np.degrees(hi):.1f}]")
    return out


def _jacobian(joints_rad: np.ndarray, tcp_offset: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (6x6: linear rows, then angular rows) of the TCP in the base frame."""
    frames = np.stack(_link_transforms(joints_rad))
    tip = frames[-1, :3, :3] @ tcp_offset + frames[-1, :3, 3]
    z = frames[:, :3, 2]            # (6, 3): each joint's axis
    r = tip - frames[:, :3, 3]      # (6, 3): from each joint to the TCP
    jac = np.empty((6, 6))
    jac[:3] = np.cross(z, r).T      # one vectorised cross product (per-joint calls dominated the cost)
    jac[3:] = z.T
    return jac


# Weight of orientation error against position error in the IK residual: 0.1 m per rad makes
# one degree count about as much as 1.7 mm.
_ROTATION_WEIGHT_M = 0.1


# The wrist centre (frame 5's origin, where joints 5 and 6 meet) lies LITE6_MDH[5] d before the
# flange along its z; from joint 2's axis (frame 2's origin, d1 above the base) it is at most the
# upper arm (a3) plus the forearm (a4, d4 of joint 4) away, whatever the joints.
_WRIST_BEFORE_FLANGE_M = float(LITE6_MDH[5, 1])
_SHOULDER = np.array([0.0, 0.0, float(LITE6_MDH[0, 1])])
_ARM_REACH_M = float(LITE6_MDH[2, 3] + np.hypot(LITE6_MDH[3, 3], LITE6_MDH[3, 1]))
_REACH_SLACK_M = 0.001


def _beyond_reach_m(target: Pose, tcp: Pose) -> float:
    """How far (m) the wrist centre for TCP pose `target` lies beyond the arm's reach (<= 0: maybe reachable)."""
    flange = target @ tcp.inverse()
    wrist = flange.position_m - _WRIST_BEFORE_FLANGE_M * flange.axis(2)
    return float(np.linalg.norm(wrist - _SHOULDER) - _ARM_REACH_M - _REACH_SLACK_M)


def inverse_kinematics(target: Pose, tcp: Pose | None = None, seed_rad=None,
                       position_tol_m: float = 1e-5, rotation_tol_rad: float = 1e-4,
                       extra_seeds: int = 12, rng_seed: int = 0) -> IKResult:
    """Joint angles within the limits that put the TCP at `target` (base frame).

    Bounded least squares (scipy `least_squares`, trust-region reflective) from `seed_rad`
    (default: a ready pose), then from `extra_seeds` further seeds drawn with `rng_seed` if
    the first start does not converge, then from 3 x `extra_seeds` more. Raises UnreachableError
    when none reaches tolerance.
    """
    tcp = tcp or Pose.identity()
    tcp_offset = tcp.position_m
    tcp_rot = tcp.rotation
    flange_target_rot = target.rotation * tcp_rot.inv()
    target_pos = target.position_m
    beyond = _beyond_reach_m(target, tcp)
    if beyond > 0.0:
        # certainly out of reach: the 49 least-squares starts below would take most of a second to say so
        # (the clearing loop asks this of every free slot of a place area)
        raise UnreachableError(f"pose {target!r} is out of the Lite 6's reach: its wrist is {beyond * 1000:.1f} mm "
                               "beyond what the upper arm and forearm reach; move the target closer")
    lo, hi = LITE6_JOINT_LIMITS_RAD[:, 0], LITE6_JOINT_LIMITS_RAD[:, 1]

    def residual(q):
        f = _link_transforms(q)[-1]
        tip = f[:3, :3] @ tcp_offset + f[:3, 3]
        # Orientation error as the rotation vector taking the current flange to the target.
        rot_err = (flange_target_rot * Rotation.from_matrix(f[:3, :3]).inv()).as_rotvec()
        return np.concatenate([tip - target_pos, -_ROTATION_WEIGHT_M * rot_err])

    def jac(q):
        j = _jacobian(q, tcp_offset)
        # d(rot_err)/dq ~ -J_w near the solution; residual carries -w * rot_err.
        j[3:] *= _ROTATION_WEIGHT_M
        return j

    seeds = [np.clip(_check_joints(seed_rad) if seed_rad is not None else LITE6_READY_JOINTS_RAD, lo, hi)]
    rng = np.random.default_rng(rng_seed)
    # Extra seeds stay in the ranges a pick uses, so that solutions do not wind J1/J4/J6 around.
    extra_lo = np.radians([-170, -120, 0, -180, -120, -180])
    extra_hi = np.radians([170, 120, 250, 180, 120, 180])
    seeds += [rng.uniform(extra_lo, extra_hi) for _ in range(extra_seeds)]
    # Then, only if none of those converges, a second round of 3x as many from the same stream:
    # a contorted pose near the joint limits (J1 150, J2 -100, J5 -110 deg, found by the property
    # test) needed 24; a target truly out of reach costs the extra round only when refused.
    retry = [rng.uniform(extra_lo, extra_hi) for _ in range(3 * extra_seeds)]
    best = None
    for seed in seeds + retry:
        sol = least_squares(residual, seed, jac=jac, bounds=(lo, hi), method="trf",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
        r = residual(sol.x)
        pos_err = float(np.linalg.norm(r[:3]))
        rot_err = float(np.linalg.norm(r[3:]) / _ROTATION_WEIGHT_M)
        result = IKResult(sol.x, pos_err, rot_err)
        if best is None or pos_err + rot_err * _ROTATION_WEIGHT_M < best.position_error_m + best.rotation_error_rad * _ROTATION_WEIGHT_M:
            best = result
        if pos_err <= position_tol_m and rot_err <= rotation_tol_rad:
            return result
    raise UnreachableError(
        f"pose {target!r} is out of the Lite 6's reach within its joint limits "
        f"(best attempt misses by {best.position_error_m * 1000:.1f} mm and "
        f"{np.degrees(best.rotation_error_rad):.1f} deg); move the target closer or change its orientation")
