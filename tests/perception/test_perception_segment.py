"""The training-free depth segmenter against the synthetic camera's ground-truth masks."""

import numpy as np
import pytest

from gripsense.camera import Frame, Intrinsics
from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view, scene_camera
from gripsense.errors import InputError
from gripsense.objects import get_object
from gripsense.perception.segment import segment


def _iou(a, b):
    return (a & b).sum() / max(1, (a | b).sum())


@pytest.mark.parametrize("name", ["ball", "bottle", "paper_cup", "box", "wooden_block"])
def test_depth_segmenter_finds_each_object(name, monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    f = scene_camera(name, seed=21, tilt_rad=0.2).capture()
    assert _iou(segment(f), f.truth.mask) > 0.9


def test_target_nearest_the_image_centre_wins_over_a_distractor(monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    box, ball = get_object("box"), get_object("ball")
    cam = SyntheticCamera(Placement(ball, 0.30, 0.0), overhead_view(0.30, 0.0, 0.4), seed=1,
                          others=[Placement(box, 0.30, 0.13, 0.2)])
    f = cam.capture()
    mask = segment(f)
    assert _iou(mask, f.truth.mask) > 0.9


def test_empty_table_gives_an_empty_mask(monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    far = Placement(get_object("ball"), 3.0, 3.0)       # out of view
    f = SyntheticCamera(far, overhead_view(0.3, 0.0, 0.4), seed=2).capture()
    assert not segment(f).any()


def test_frame_without_depth_is_a_clear_error():
    intr = Intrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)
    f = Frame(np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64), np.float32), intr)
    with pytest.raises(InputError, match="no valid depth"):
        segment(f, checkpoint=None)
