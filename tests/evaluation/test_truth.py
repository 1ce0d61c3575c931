"""Ground truth and the jaw and vacuum criteria of the held-out suite, on hand-made cases."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.evaluation.suite import Placed, catalogue
from gripsense.evaluation.truth import (VACUUM_THRESHOLD_M, judge_jaw, object_truth, top_down_grasp, true_grasp,
                                        vacuum_point_ok, vacuum_right)


def _truth(name):
    return object_truth(catalogue()[name])


def test_box_12x9_is_vacuum_suitable_and_jaw_takeable():
    t = _truth("box")
    assert t.vacuum_suitable and not t.vacuum_borderline
    assert t.vacuum_diameter_m == pytest.approx(0.09, abs=0.001)
    assert t.jaw_takeable and t.width_m == pytest.approx(0.09, abs=0.001)
    assert not t.round and len(t.narrow_yaws) == 1 and np.degrees(t.narrow_yaws[0]) == pytest.approx(90, abs=1)


def test_balls_are_not_for_the_cup_and_the_big_one_is_too_wide():
    ball = _truth("ball")
    assert not ball.vacuum_suitable and ball.jaw_takeable and ball.round
    assert ball.width_m == pytest.approx(0.068, abs=0.001)
    big = _truth("ball_14cm")
    assert not big.vacuum_suitable and not big.jaw_takeable


def test_open_cup_floor_is_wide_but_blocked_by_the_wall():
    t = _truth("paper_cup")
    floor = max(t.faces, key=lambda f: f.diameter_unblocked_m)
    assert floor.diameter_unblocked_m > VACUUM_THRESHOLD_M        # the paper's algorithm would take it
    assert not t.vacuum_suitable                                  # the tool's body meets the wall
    assert _truth("cup_inverted").vacuum_suitable                 # upside down, its flat bottom is free


def test_borderline_object_takes_either_answer():
    t = _truth("box_6x3.5x9")
    assert t.vacuum_borderline
    assert vacuum_right(t, True) and vacuum_right(t, False)
    box = _truth("box")
    assert vacuum_right(box, True) and not vacuum_right(box, False)


def test_plate_centre_takes_the_cup_and_prisms_have_several_narrow_axes():
    plate = _truth("plate_18cm")
    assert plate.vacuum_suitable and not plate.jaw_takeable
    hexagon = _truth("hex_prism_5cm")
    assert sorted(np.round(np.degrees(hexagon.narrow_yaws))) == [0, 60, 120]
    assert sorted(np.round(np.degrees(_truth("cube_6cm").narrow_yaws))) == [0, 90]


PLACED = Placed(catalogue()["box"], 0.29, -0.03, np.radians(25))


def test_jaw_criteria_accept_the_obvious_grasp_and_reject_the_wrong_ones():
    t = _truth("box")
    q, p = true_grasp(t, PLACED)
    good = judge_jaw(t, PLACED, q, p)
    assert good.right and good.axis_err_deg < 0.5 and good.centre_err_m < 0.001
    narrow = t.narrow_yaws[0] + PLACED.yaw_rad
    off_axis = judge_jaw(t, PLACED, *top_down_grasp(narrow + np.radians(20), p))
    assert not off_axis.right and off_axis.axis_err_deg == pytest.approx(20, abs=0.5)
    assert judge_jaw(t, PLACED, *top_down_grasp(narrow + np.radians(10), p)).right
    assert judge_jaw(t, PLACED, *top_down_grasp(narrow + np.pi, p)).right          # the jaw flip is the same grasp
    # 15 mm off centre (along the box's long side, where the jaws do not centre it), or pads above the box.
    along = np.array([np.cos(PLACED.yaw_rad), np.sin(PLACED.yaw_rad), 0.0])
    off_centre = judge_jaw(t, PLACED, q, p + 0.015 * along)
    assert not off_centre.right and off_centre.centre_err_m == pytest.approx(0.015, abs=0.001)
    above = judge_jaw(t, PLACED, q, p + np.array([0, 0, 0.06]))
    assert not above.right and any("pads" in f for f in above.failures)
    assert not judge_jaw(t, PLACED, q, p * [1, 1, 0] - [0, 0, 0.001]).right        # TCP under the table top


def test_approach_along_a_tilted_face_is_right_and_a_tilted_approach_elsewhere_is_not():
    spec = catalogue()["box_tilted_15deg"]
    t = object_truth(spec)
    placed = Placed(spec, 0.27, 0.0, 0.0)
    q, p = true_grasp(t, placed)
    assert judge_jaw(t, placed, q, p).right
    R = Rotation.from_quat(q[[1, 2, 3, 0]])
    # The box leans 15 deg about base x (its long axis, at yaw 0): the tool turned the same way
    # approaches along the top face's inward normal; turned 30 deg the other way it is off both.
    along_face = Rotation.from_euler("x", np.radians(15)) * R
    across = Rotation.from_euler("x", np.radians(-30)) * R
    qa = along_face.as_quat()
    qc = across.as_quat()
    assert judge_jaw(t, placed, qa[[3, 0, 1, 2]], p).approach_err_deg < 1.0
    assert not judge_jaw(t, placed, qc[[3, 0, 1, 2]], p).right


def test_suction_point_must_sit_where_the_circle_fits():
    t = _truth("box")
    placed = Placed(catalogue()["box"], 0.27, 0.02, 0.0)
    assert vacuum_point_ok(t, placed, [0.27, 0.02, 0.06])
    assert vacuum_point_ok(t, placed, [0.27 + 0.04, 0.02, 0.06])          # 2 cm from the short edge: 3.4 cm fits
    assert not vacuum_point_ok(t, placed, [0.27 + 0.055, 0.02, 0.06])     # 5 mm from the edge
    assert not vacuum_point_ok(t, placed, [0.27, 0.02, 0.03])             # inside the box, off the face
