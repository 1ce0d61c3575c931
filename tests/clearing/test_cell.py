"""The packaged clearing cell: valid, its camera at the initial pose sees the whole pick area (a bottle's
top included), and both tools reach every corner of it, placing where the place area's packing starts."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.arm import Pose, kinematics
from gripsense.camera.frame import D435I_COLOR_640X480
from gripsense.camera.mount import camera_pose
from gripsense.clearing.place import PlaceArea
from gripsense.clearing.scene import clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.motion import plan_pick
from gripsense.objects import get_object
from gripsense.pipeline.rig import hand_eye

CELL = load_cell(clearing_cell_path())


def _corners(box, grow_m=0.0):
    (x0, x1), (y0, y1) = box.x_m, box.y_m
    return [(x, y) for x in (x0 - grow_m, x1 + grow_m) for y in (y0 - grow_m, y1 + grow_m)]


def test_the_clearing_cell_is_larger_and_faster_than_the_example():
    example = load_cell(None)
    area = lambda c: np.ptp(c.pick_area.x_m) * np.ptp(c.pick_area.y_m)
    assert area(CELL) >= 1.6 * area(example)
    assert CELL.arm.speed_m_s <= 0.5 / 2 and CELL.arm.joint_speed_deg_s <= 180 / 2   # half the Lite 6's limits
    assert CELL.motion.slow_speed_m_s > example.motion.slow_speed_m_s


def test_the_camera_at_the_initial_pose_sees_the_pick_area_and_a_bottles_top_anywhere_in_it():
    flange = kinematics.forward_kinematics(np.radians(CELL.arm.initial_joints_deg))
    T = camera_pose(flange.as_matrix(), hand_eye(CELL))
    intr = D435I_COLOR_640X480
    bottle = get_object("bottle")
    points = [(x, y, 0.0) for x, y in _corners(CELL.pick_area)]
    points += [(x, y, bottle.top_height_m) for x, y in _corners(CELL.pick_area, bottle.radius_m)]
    for p in points:
        c = np.linalg.inv(T) @ np.append(p, 1.0)
        assert c[2] > 0.17, f"{p} is nearer than the D435i's minimum depth"
        u, v = intr.fx * c[0] / c[2] + intr.cx, intr.fy * c[1] / c[2] + intr.cy
        assert 0 <= u <= intr.width - 1 and 0 <= v <= intr.height - 1, f"{p} is out of view at ({u:.0f}, {v:.0f})"


def _place_targets():
    """The place area's first slot (packing starts at its corner by the base, far from the pick area) and its middle."""
    area = PlaceArea(CELL)
    xs, ys = np.meshgrid(area.origin[0] + 0.005 * np.arange(area.usable.shape[0]),
                         area.origin[1] + 0.005 * np.arange(area.usable.shape[1]), indexing="ij")
    x, y = xs[area.usable], ys[area.usable]
    assert area.usable.sum() * 0.005 ** 2 > 0.04, "room for 8 objects"
    first = np.argmin(np.abs(x - area.origin[0]) + np.abs(y - area.slots[0][1]))
    return [(x[first] + 0.04, y[first] - 0.04), tuple(CELL.place.position_m[:2])]


@pytest.mark.parametrize("tool, height_m", [("parallel", 0.02), ("parallel", 0.15), ("vacuum", 0.03),
                                            ("vacuum", 0.21)])
def test_both_tools_reach_every_corner_of_the_pick_area_and_the_place_areas_first_slot(tool, height_m):
    top = 0.2 if tool == "parallel" else height_m
    for x, y in _corners(CELL.pick_area):
        for yaw in (0.0, 90.0):
            grasp = Pose(np.array([x, y, height_m]), Rotation.from_euler("xz", [180.0, yaw], degrees=True))
            for place in _place_targets():
                plan_pick(grasp, tool, CELL, place_position_m=(*place, 0.0), object_top_z_m=top)
