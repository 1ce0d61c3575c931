"""Quaternion and rotation helpers for grasp labels: [w, x, y, z] order, NumPy and PyTorch.

Conventions (issue 6): a grasp orientation is the TCP frame in the arm base frame. TCP z is the
approach direction (gripper into object), y the jaw closing axis, x = y × z. The jaw looks the
same after 180° about its own z, so q and q ⊗ (0, 0, 0, 1) are the same grasp.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

# 180° about the TCP's own z axis: the parallel jaw's symmetry, applied on the right (body frame).
JAW_FLIP_WXYZ = np.array([0.0, 0.0, 0.0, 1.0])
_TIE_EPS = 1e-9


def to_rotation(q_wxyz: np.ndarray) -> Rotation:
    """A scipy Rotation from (..., 4) quaternions in [w, x, y, z] order (normalised by scipy)."""
    return Rotation.from_quat(np.asarray(q_wxyz, dtype=float), scalar_first=True)


def from_rotation(rotation: Rotation) -> np.ndarray:
    """(..., 4) [w, x, y, z] quaternions of a scipy Rotation, real part made non-negative."""
    return canonical_real_part(rotation.as_quat(scalar_first=True))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of [w, x, y, z] quaternions, broadcasting over leading axes."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def z_rotation_wxyz(theta_rad) -> np.ndarray:
    """Quaternion(s) of a rotation by `theta_rad` about base z."""
    half = 0.5 * np.asarray(theta_rad, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


def canonical_real_part(q_wxyz: np.ndarray) -> np.ndarray:
    """The paper's eq. 3 (dataset B): flip q so that its real part is non-negative.

    Top-down grasps have w = 0 exactly, where eq. 3 does not decide; the tie is broken by the
    first non-zero of x, y, z being positive, so that every rotation has one representative.
    """
    q = np.array(q_wxyz, dtype=float)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    key = np.zeros(q.shape[:-1])
    decided = np.zeros(q.shape[:-1], dtype=bool)
    for axis in range(4):
        component = q[..., axis]
        take = ~decided & (np.abs(component) > _TIE_EPS)
        key = np.where(take, component, key)
        decided |= take
    return np.where((key < 0)[..., None], -q, q)


def random_sign(q_wxyz: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Dataset A (Q-PointNet's manipulation): multiply each quaternion by -1 with probability 1/2."""
    q = np.asarray(q_wxyz, dtype=float)
    signs = rng.choice([-1.0, 1.0], size=q.shape[:-1])
    return q * signs[..., None]


def geodesic_deg(q_pred: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """The paper's eq. 2, in degrees: 2 acos |q_true · q_pred| (sign-invariant)."""
    p = np.asarray(q_pred, dtype=float)
    t = np.asarray(q_true, dtype=float)
    p = p / np.linalg.norm(p, axis=-1, keepdims=True)
    t = t / np.linalg.norm(t, axis=-1, keepdims=True)
    dot = np.clip(np.abs(np.sum(p * t, axis=-1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def equivalent_grasps(q_wxyz: np.ndarray, yaw_order: int) -> np.ndarray:
    """(..., 8, 4): the grasps that act the same as q on an object with `yaw_order`-fold symmetry
    about base z (0 = continuous: the label already holds the canonical yaw), times the jaw flip."""
    q = np.asarray(q_wxyz, dtype=float)
    steps = max(int(yaw_order), 1)
    out = []
    for k in range(4):
        about_z = z_rotation_wxyz(2.0 * np.pi * (k % steps) / steps)
        turned = quat_multiply(about_z, q)
        out.append(turned)
        out.append(quat_multiply(turned, JAW_FLIP_WXYZ))
    return np.stack(out, axis=-2)


def approach_axis(q_wxyz: np.ndarray) -> np.ndarray:
    """(..., 3): the TCP z axis (approach direction) in the base frame."""
    return to_rotation(q_wxyz).as_matrix()[..., :, 2]


def symmetric_error_deg(q_pred: np.ndarray, q_true: np.ndarray, yaw_order) -> np.ndarray:
    """Geodesic error in degrees to the nearest equivalent grasp: the jaw's 180° flip always,
    the object's yaw symmetry where known; continuous symmetry (order 0) compares approach axes."""
    q_pred = np.atleast_2d(np.asarray(q_pred, dtype=float))
    q_true = np.atleast_2d(np.asarray(q_true, dtype=float))
    orders = np.broadcast_to(np.asarray(yaw_order, dtype=int), q_pred.shape[:1])
    errors = np.empty(len(q_pred))
    for i, (p, t, order) in enumerate(zip(q_pred, q_true, orders)):
        if order == 0:
            cos = np.clip(np.dot(approach_axis(p), approach_axis(t)), -1.0, 1.0)
            errors[i] = np.degrees(np.arccos(cos))
        else:
            errors[i] = geodesic_deg(p[None], equivalent_grasps(t, order)).min()
    return errors
