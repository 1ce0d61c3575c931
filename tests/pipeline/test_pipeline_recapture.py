"""The camera pose that brings a target cut by the image edge into view (pure geometry)."""

import numpy as np
import pytest

from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view
from gripsense.errors import InputError
from gripsense.objects import get_object
from gripsense.perception.segment import segment_target
from gripsense.pipeline.recapture import recapture_view

BOX = get_object("box")


def _iou(a, b):
    return (a & b).sum() / max(1, (a | b).sum())


def _distance_to_axis(T, point):
    d = point - T[:3, 3]
    axis = T[:3, 2]
    return float(np.linalg.norm(d - (d @ axis) * axis))


@pytest.mark.parametrize("tilt", [0.0, 0.25])
def test_the_new_view_slides_the_camera_towards_the_cut_and_sees_all_of_the_box(tilt, monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    box = Placement(BOX, 0.30, 0.21)            # half of it beyond the image's left edge (base +y)
    T = overhead_view(0.30, 0.0, 0.45, tilt_rad=tilt)
    f = SyntheticCamera(box, T, seed=0).capture()
    tm = segment_target(f)
    whole = SyntheticCamera(box, overhead_view(0.30, 0.21, 0.45), seed=0).capture().truth.mask.sum()
    assert tm.cut_by_edge and tm.mask.sum() < 0.75 * whole
    view = recapture_view(f, tm.mask, T)
    assert np.allclose(view.T_base_camera[:3, :3], T[:3, :3])                 # orientation kept
    assert view.shift_m[2] == 0.0 and view.T_base_camera[2, 3] == pytest.approx(T[2, 3])   # height kept
    assert view.shift_m[1] > 0.15 and abs(view.shift_m[0]) < 0.05            # towards the cut edge
    assert _distance_to_axis(view.T_base_camera, view.aim_base_m) < 1e-6     # the new axis passes the aim
    again = SyntheticCamera(box, view.T_base_camera, seed=0).capture()
    tm2 = segment_target(again)
    assert not tm2.cut_by_edge and _iou(tm2.mask, again.truth.mask) > 0.95


def test_nothing_to_recapture_and_bad_input_are_clear_errors(monkeypatch):
    monkeypatch.delenv("GRIPSENSE_DETECTOR", raising=False)
    T = overhead_view(0.30, 0.0, 0.45)
    f = SyntheticCamera(Placement(BOX, 0.30, 0.0), T, seed=0).capture()
    mask = segment_target(f).mask
    with pytest.raises(InputError, match="not cut by the image edge"):
        recapture_view(f, mask, T)
    cut = np.zeros_like(mask)
    cut[200:260, :40] = True
    with pytest.raises(InputError, match="4x4"):
        recapture_view(f, cut, np.eye(3))
    sideways = np.eye(4)
    sideways[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]     # optical axis along base x
    sideways[2, 3] = 0.2
    with pytest.raises(InputError, match="horizontally"):
        recapture_view(f, cut, sideways)
