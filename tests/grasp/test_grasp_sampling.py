"""Farthest point sampling, ball query and grouping against plain definitions and the popular code."""

import numpy as np
import torch
from hypothesis import given, settings, strategies as st

from gripsense.grasp import reference, sampling
from gripsense.grasp.sampling import ball_query, farthest_point_sample, gather_points


def plain_fps(points: np.ndarray, npoint: int, start: int) -> list[int]:
    chosen = [start]
    nearest = np.full(len(points), np.inf)
    for _ in range(npoint - 1):
        nearest = np.minimum(nearest, ((points - points[chosen[-1]]) ** 2).sum(1))
        chosen.append(int(nearest.argmax()))
    return chosen


def clouds(batch=3, n=200, seed=0):
    return torch.from_numpy(np.random.default_rng(seed).normal(size=(batch, n, 3)).astype(np.float32))


def test_fps_matches_the_definition_from_the_point_farthest_from_the_centroid():
    xyz = clouds()
    got = farthest_point_sample(xyz, 50)
    for b in range(len(xyz)):
        p = xyz[b].double().numpy()
        start = int(((p - p.mean(0)) ** 2).sum(1).argmax())
        assert got[b].tolist() == plain_fps(p, 50, start)


def test_fps_paths_agree():
    xyz = clouds(2, 300, 1)
    centred = xyz - xyz.mean(1, keepdim=True)
    start = (centred ** 2).sum(-1).argmax(1)
    table = sampling.square_distance(xyz, xyz)
    numpy_path = sampling._fps_table_numpy(table.numpy(), 64, start.numpy())
    assert np.array_equal(numpy_path, sampling._fps_table_torch(table, 64, start).numpy())
    assert np.array_equal(numpy_path, sampling._fps_stepwise(xyz, 64, start).numpy())
    assert np.array_equal(numpy_path, sampling._fps_rows_numpy(xyz.numpy(), 64, start.numpy()))


@settings(max_examples=20)
@given(st.integers(0, 2**31 - 1), st.floats(-np.pi, np.pi))
def test_fps_ignores_point_order_and_rotation(seed, angle):
    xyz = clouds(1, 120, seed)
    perm = torch.from_numpy(np.random.default_rng(seed).permutation(120))
    c, s = np.cos(angle), np.sin(angle)
    rz = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=torch.float32)
    base = set(xyz[0][farthest_point_sample(xyz, 30)[0]].numpy().round(4).ravel())
    permuted = xyz[:, perm]
    assert set(permuted[0][farthest_point_sample(permuted, 30)[0]].numpy().round(4).ravel()) == base
    rotated = xyz @ rz.T
    idx = farthest_point_sample(rotated, 30)[0]
    assert torch.equal(idx, farthest_point_sample(xyz, 30)[0])


def test_fps_indices_are_distinct_and_reject_bad_counts():
    idx = farthest_point_sample(clouds(2, 100), 100)
    assert all(len(set(row.tolist())) == 100 for row in idx)
    for bad in (0, 101):
        try:
            farthest_point_sample(clouds(1, 100), bad)
        except ValueError as exc:
            assert "npoint" in str(exc)
        else:
            raise AssertionError("accepted a bad sample count")


def test_ball_query_matches_the_sort_based_popular_code():
    xyz = clouds(2, 400, 3) * 0.5
    centres = gather_points(xyz, farthest_point_sample(xyz, 64))
    for radius, k in ((0.2, 16), (0.4, 32), (5.0, 8)):
        assert torch.equal(ball_query(xyz, centres, radius, k), reference.query_ball_point(radius, k, xyz, centres))


def test_ball_query_pads_short_groups_with_the_first_member():
    xyz = torch.tensor([[[0.0, 0, 0], [0.05, 0, 0], [1.0, 0, 0], [0.0, 0.08, 0]]])
    groups = ball_query(xyz, xyz[:, :1], 0.1, 6)
    assert groups[0, 0].tolist() == [0, 1, 3, 0, 0, 0]
    assert ball_query(xyz, xyz[:, 2:3], 0.1, 3)[0, 0].tolist() == [2, 2, 2]


def test_gather_points_picks_per_cloud():
    points = torch.arange(2 * 5 * 2, dtype=torch.float32).view(2, 5, 2)
    index = torch.tensor([[[4, 0]], [[1, 1]]])
    out = gather_points(points, index)
    assert out.shape == (2, 1, 2, 2)
    assert torch.equal(out[0, 0], points[0, [4, 0]]) and torch.equal(out[1, 0], points[1, [1, 1]])


def test_fps_in_chunks_equals_one_pass():
    xyz = clouds(10, 1024, 2)          # 10 x 1024 x 1024 entries: two table chunks
    centred = xyz - xyz.mean(1, keepdim=True)
    start = (centred ** 2).sum(-1).argmax(1)
    assert torch.equal(farthest_point_sample(xyz, 40), sampling._fps_stepwise(xyz, 40, start))
