"""A segment with fewer points than the grasp planner needs is no candidate: it ended a whole `bench clear`
run ("point cloud: only 7 points, need at least 16") on seed 0's scenes with the clearing cell."""

import numpy as np

from gripsense.clearing import choose, split
from gripsense.clearing.scene import clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.grasp.dataset import MIN_POINTS


class _Cloud:
    def __init__(self, points):
        self.points = points


def test_a_segment_with_too_few_points_is_passed_over(monkeypatch):
    cell = load_cell(clearing_cell_path())
    mask = np.ones((4, 200), bool)                       # enough pixels; its cloud is what is too small
    clouds = {1: np.tile([0.25, 0.0, 0.05], (MIN_POINTS - 1, 1)), 2: np.tile([0.26, 0.01, 0.05], (MIN_POINTS, 1))}
    monkeypatch.setattr(split, "object_masks", lambda frame: [mask, mask])
    calls = iter([clouds[1], clouds[2]])
    monkeypatch.setattr(choose, "object_cloud", lambda frame, m, T: next(calls))
    monkeypatch.setattr(choose, "voxel_downsample", lambda pts, voxel: pts)
    monkeypatch.setattr(choose, "clean_object_cloud", lambda pts: _Cloud(pts))
    found = choose.candidates(type("Frame", (), {"color_rgb": None}), np.eye(4), cell)
    assert [c.label for c in found] == [2]
