"""Training losses on network outputs: Euclidean (eq. 1), geodesic (eq. 2), symmetric-aware.

The geodesic angle is computed as 2·atan2(|r_xyz|, |r_w|) of the relative rotation r, with a
small floor under the norm, instead of 2·acos|q·p|: arccos has an unbounded gradient at 1,
exactly where a converged model sits, while this form has a bounded gradient everywhere.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

LOSSES = ("euclidean", "geodesic")
_NORM_FLOOR = 1e-12


def quat_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product of [w, x, y, z] quaternions, broadcasting."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz,
                        aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx,
                        aw * bz + ax * by - ay * bx + az * bw], -1)


def sixd_to_matrix(x: torch.Tensor) -> torch.Tensor:
    """(B, 6) -> (B, 3, 3): Gram-Schmidt of two 3-vectors into the first two columns."""
    a, b = x[..., :3], x[..., 3:]
    c1 = F.normalize(a, dim=-1, eps=1e-8)
    c2 = F.normalize(b - (c1 * b).sum(-1, keepdim=True) * c1, dim=-1, eps=1e-8)
    return torch.stack([c1, c2, torch.cross(c1, c2, dim=-1)], -1)


def matrix_to_quaternion(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrices -> (..., 4) unit [w, x, y, z], each from its best-conditioned
    of the four standard formulas (Shepperd), so the gradient stays finite everywhere."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace4 = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                          1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    root = torch.sqrt(trace4.clamp_min(1e-8))
    d21, d12 = m[..., 2, 1], m[..., 1, 2]
    d02, d20 = m[..., 0, 2], m[..., 2, 0]
    d10, d01 = m[..., 1, 0], m[..., 0, 1]
    candidates = torch.stack([
        torch.stack([root[..., 0] ** 2, d21 - d12, d02 - d20, d10 - d01], -1) / (2 * root[..., 0:1]),
        torch.stack([d21 - d12, root[..., 1] ** 2, d01 + d10, d02 + d20], -1) / (2 * root[..., 1:2]),
        torch.stack([d02 - d20, d01 + d10, root[..., 2] ** 2, d12 + d21], -1) / (2 * root[..., 2:3]),
        torch.stack([d10 - d01, d20 + d02, d21 + d12, root[..., 3] ** 2], -1) / (2 * root[..., 3:4]),
    ], -2)
    best = trace4.argmax(-1)
    q = candidates.gather(-2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    return F.normalize(q, dim=-1)


def output_to_quaternion(output: torch.Tensor, head: str) -> torch.Tensor:
    """Network output -> quaternion: the raw 4 values (eq. 1 uses them as they are) or, for the
    6-D head, the unit quaternion of its rotation."""
    if head == "6d":
        return matrix_to_quaternion(sixd_to_matrix(output))
    return output


def geodesic_angle(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Rotation angle in radians between quaternions (any norm, either sign), eq. 2 made safe."""
    p = F.normalize(pred, dim=-1, eps=1e-8)
    t = F.normalize(target, dim=-1, eps=1e-8)
    conj = t * torch.tensor([1.0, -1.0, -1.0, -1.0], dtype=t.dtype, device=t.device)
    r = quat_multiply(conj, p)
    vector = torch.sqrt((r[..., 1:] ** 2).sum(-1) + _NORM_FLOOR)
    return 2.0 * torch.atan2(vector, r[..., 0].abs())


def approach_axis(q: torch.Tensor) -> torch.Tensor:
    """(..., 3) TCP z axis (the approach) in the base frame of (..., 4) quaternions of any norm."""
    w, x, y, z = F.normalize(q, dim=-1, eps=1e-8).unbind(-1)
    return torch.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)


def approach_angle(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Angle in radians between the approach axes, as atan2 for a bounded gradient."""
    a, b = approach_axis(pred), approach_axis(target)
    sine = torch.sqrt((torch.cross(a, b, dim=-1) ** 2).sum(-1) + _NORM_FLOOR)
    return torch.atan2(sine, (a * b).sum(-1))


def euclidean_distance(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Eq. 1: ||q_gt - q_pred||_2 per sample (sign-sensitive, as the paper's baseline)."""
    return torch.sqrt(((target - pred) ** 2).sum(-1) + _NORM_FLOOR)


def grasp_loss(output: torch.Tensor, target: torch.Tensor, loss: str, head: str = "quat",
               equivalents: torch.Tensor | None = None, yaw_free: torch.Tensor | None = None) -> torch.Tensor:
    """Mean loss over the batch. target (B, 4); with `equivalents` (B, K, 4) the loss is the
    smallest over the equivalent grasps (jaw flip, object symmetry), and for Euclidean also over
    their signs: the symmetric-aware option beyond the paper. Samples marked `yaw_free` (B,)
    (round objects, with the symmetric loss) are compared by approach axis only, as the
    symmetric-aware test error compares them."""
    q = output_to_quaternion(output, head)
    distance = geodesic_angle if loss == "geodesic" else euclidean_distance
    if loss not in LOSSES:
        raise ValueError(f"unknown loss {loss!r}: choose one of {', '.join(LOSSES)}")
    if equivalents is None:
        return distance(q, target).mean()
    candidates = equivalents if loss == "geodesic" else torch.cat([equivalents, -equivalents], 1)
    per = distance(q.unsqueeze(1), candidates).min(1).values
    if yaw_free is not None:
        axis = approach_angle(q, target)
        if loss == "euclidean":   # the chord between unit approach axes, as eq. 1 is a chord
            axis = 2.0 * torch.sin(0.5 * axis)
        per = torch.where(yaw_free, axis, per)
    return per.mean()
