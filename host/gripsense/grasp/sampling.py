"""Batched farthest point sampling, ball query and grouping for PointNet++, on CPU or CUDA.

Deterministic by construction: sampling starts at each cloud's point farthest from its
centroid (so the result does not depend on point order, a random start or a rotation), and a
ball query returns the first `nsample` neighbours in index order, exactly what the popular
implementation's full sort of the distance matrix returns, found with a top-k of a masked key
instead. Farthest point sampling is sequential in the number of samples by definition; each
step here is one vectorised update over the whole batch against a distance table computed
once, and a training run computes every cloud's sampling plan once, not every step.
"""

from __future__ import annotations

import numpy as np
import torch

# Clouds are sampled in chunks whose pairwise tables (chunk x points x points) stay below this
# many entries; each sampling step is then a row lookup. Clouds too large for one table
# compute distances to the new point at each step.
_TABLE_LIMIT = 1 << 23
_ROWS_BATCH = 2


def square_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, S, N) squared distances between a (B, S, 3) and b (B, N, 3), never negative."""
    d = (a * a).sum(-1, keepdim=True) + (b * b).sum(-1).unsqueeze(1) - 2.0 * (a @ b.transpose(1, 2))
    return d.clamp_min_(0.0)


def farthest_point_sample(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """(B, npoint) indices of farthest point samples of the (B, N, 3) clouds `xyz`."""
    batch, n, _ = xyz.shape
    if not 0 < npoint <= n:
        raise ValueError(f"farthest_point_sample: npoint must be in 1..{n}, got {npoint}")
    xyz = xyz.detach()
    centred = xyz - xyz.mean(1, keepdim=True)
    start = (centred * centred).sum(-1).argmax(1)
    if xyz.device.type == "cpu" and batch <= _ROWS_BATCH:
        # A single cloud (inference): distances to each new sample in preallocated buffers
        # beat building the full table, whose fresh megabytes fault in page by page.
        return torch.from_numpy(_fps_rows_numpy(xyz.float().numpy(), npoint, start.numpy()))
    if n * n > _TABLE_LIMIT:
        return _fps_stepwise(xyz, npoint, start)
    chunk = max(1, _TABLE_LIMIT // (n * n))
    parts = []
    for first in range(0, batch, chunk):
        part, part_start = xyz[first:first + chunk], start[first:first + chunk]
        table = square_distance(part, part)
        if xyz.device.type == "cpu":
            # On the CPU a NumPy step costs a few microseconds against about 15 for PyTorch's
            # dispatch, and the sampling loop is nothing but such steps.
            parts.append(torch.from_numpy(_fps_table_numpy(table.float().numpy(), npoint, part_start.numpy())))
        else:
            parts.append(_fps_table_torch(table, npoint, part_start))
    return torch.cat(parts)


def _fps_table_numpy(table: np.ndarray, npoint: int, start: np.ndarray) -> np.ndarray:
    rows = np.arange(table.shape[0])
    out = np.empty((table.shape[0], npoint), dtype=np.int64)
    farthest = start.astype(np.int64)
    out[:, 0] = farthest
    nearest = table[rows, farthest].copy()
    for k in range(1, npoint):
        farthest = nearest.argmax(1)
        out[:, k] = farthest
        np.minimum(nearest, table[rows, farthest], out=nearest)
    return out


def _fps_rows_numpy(xyz: np.ndarray, npoint: int, start: np.ndarray) -> np.ndarray:
    return np.stack([_fps_cloud_numpy(cloud, npoint, int(first)) for cloud, first in zip(xyz, start)])


def _fps_cloud_numpy(cloud: np.ndarray, npoint: int, first: int) -> np.ndarray:
    # One cloud, one coordinate plane at a time into preallocated buffers: each step is a
    # handful of contiguous 1-D operations, with no fancy indexing or einsum to dispatch.
    planes = [np.ascontiguousarray(cloud[:, k]) for k in range(3)]
    out = np.empty(npoint, dtype=np.int64)
    nearest = np.full(len(cloud), np.inf, dtype=cloud.dtype)
    step, delta = np.empty_like(nearest), np.empty_like(nearest)
    farthest = first
    for k in range(npoint):
        out[k] = farthest
        centre = cloud[farthest]
        np.subtract(planes[0], centre[0], out=step)
        np.multiply(step, step, out=step)
        for axis in (1, 2):
            np.subtract(planes[axis], centre[axis], out=delta)
            np.multiply(delta, delta, out=delta)
            np.add(step, delta, out=step)
        np.minimum(nearest, step, out=nearest)
        farthest = int(nearest.argmax())
    return out


def _fps_table_torch(table: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    rows = torch.arange(table.shape[0], device=table.device)
    farthest = start
    chosen = [farthest]
    nearest = table[rows, farthest].clone()
    for _ in range(npoint - 1):
        farthest = nearest.argmax(1)
        chosen.append(farthest)
        torch.minimum(nearest, table[rows, farthest], out=nearest)
    return torch.stack(chosen, 1)


def _fps_stepwise(xyz: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    rows = torch.arange(xyz.shape[0], device=xyz.device)
    farthest = start
    chosen = [farthest]
    delta = xyz - xyz[rows, farthest].unsqueeze(1)
    nearest = (delta * delta).sum(-1)
    for _ in range(npoint - 1):
        farthest = nearest.argmax(1)
        chosen.append(farthest)
        delta = xyz - xyz[rows, farthest].unsqueeze(1)
        torch.minimum(nearest, (delta * delta).sum(-1), out=nearest)
    return torch.stack(chosen, 1)


def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, nsample: int) -> torch.Tensor:
    """(B, S, nsample) indices into xyz (B, N, 3) of the first `nsample` points (in index order)
    within `radius` of each of the (B, S, 3) `centres`; short groups repeat their first member.
    Every centre must itself be a point of `xyz`, so that no group is empty."""
    n = xyz.shape[1]
    d2 = square_distance(centres, xyz)
    order = torch.arange(n, device=xyz.device, dtype=d2.dtype)
    # Points outside the ball get key n: the k smallest keys are the first k points inside.
    key = torch.where(d2 <= radius * radius, order, torch.full_like(d2, float(n)))
    k = min(nsample, n)
    first = torch.topk(key, k, dim=-1, largest=False, sorted=True).values
    first = torch.where(first >= n, first[..., :1], first).long()
    if k < nsample:
        first = torch.cat([first, first[..., :1].expand(*first.shape[:-1], nsample - k)], -1)
    return first


def gather_points(points: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """points (B, N, C) picked by index (B, ...) -> (B, ..., C)."""
    batch, n, channels = points.shape
    offsets = (torch.arange(batch, device=points.device) * n).view(batch, *([1] * (index.dim() - 1)))
    flat = (index + offsets).reshape(-1)
    return points.reshape(batch * n, channels)[flat].view(*index.shape, channels)
