"""What the capture shows standing on the table is judged against the table it sees, not the base frame's z = 0."""

import numpy as np
from scipy.spatial.transform import Rotation

from clutter_testlib import resting
from gripsense.clearing.place import SEEN_ABOVE_TABLE_M, PlaceArea, seen_above_table
from gripsense.clearing.scene import ClutterScene, clearing_cell_path
from gripsense.clearing.segbench import view_of
from gripsense.config.cell import load_cell
from gripsense.perception.pointcloud import object_cloud

CELL = load_cell(clearing_cell_path())


def _miscalibrated(T: np.ndarray, deg: float, lift_m: float) -> np.ndarray:
    """The camera pose as a hand-eye calibration `deg` off about the camera's y axis and `lift_m`
    low would give it (the realistic profile: up to 0.5 deg and 3 mm, with 1 % of depth scale and
    2 mm of table height besides)."""
    out = np.array(T, float)
    out[:3, :3] = out[:3, :3] @ Rotation.from_euler("y", deg, degrees=True).as_matrix()
    out[2, 3] += lift_m
    return out


def _above_base_z(frame, T) -> np.ndarray:
    """The old reading: every point over SEEN_ABOVE_TABLE_M in the base frame."""
    pts = object_cloud(frame, np.isfinite(frame.depth_m) & (frame.depth_m > 0), T)
    return pts[pts[:, 2] > SEEN_ABOVE_TABLE_M]


def test_a_bare_place_area_read_through_a_tilted_calibration_still_has_room():
    """Seed 1 scene 40: the bench's errors lifted the bare table's far side over 1 cm in the base
    frame, 2903 of the place areas' 4948 cells read "standing", and two boxes found no room."""
    frame, T, _, _ = view_of(ClutterScene(None, (resting(0, "ball", 0.25, 0.0),)), CELL, seed=3)
    box = np.array([(x, y) for x in np.arange(-0.06, 0.0601, 0.005) for y in np.arange(-0.045, 0.0451, 0.005)])
    free = PlaceArea(CELL).find_slot(box)
    T_off = _miscalibrated(T, -1.0, 0.004)
    old = PlaceArea(CELL).find_slot(box, seen=_above_base_z(frame, T_off))
    assert old is None or np.hypot(*(old - free)) > 0.05, \
        "the baseline: heights over the base frame's z = 0 fill the first slots"
    for pose in (T, T_off):
        seen = seen_above_table(frame, pose)
        assert np.hypot(seen[:, 0] - 0.25, seen[:, 1]).min() < 0.03, "the ball stands where it is"
        np.testing.assert_allclose(PlaceArea(CELL).find_slot(box, seen=seen), free)
