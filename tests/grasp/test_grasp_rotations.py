"""Quaternion conventions, dataset A/B, the annotation rule and symmetric errors."""

import numpy as np
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from gripsense.camera.synthetic import Placement
from gripsense.grasp.annotate import annotate, canonical_grasp, closing_yaw, top_down_quaternion
from gripsense.grasp.rotations import (canonical_real_part, equivalent_grasps, geodesic_deg, quat_multiply,
                                       random_sign, symmetric_error_deg, to_rotation)
from gripsense.objects import get_object

angles = st.floats(-np.pi, np.pi, allow_nan=False)


def test_dataset_b_makes_the_real_part_non_negative_and_breaks_the_w_zero_tie():
    q = np.array([[-0.5, 0.5, 0.5, 0.5], [0.0, -0.6, 0.8, 0.0], [0.0, 0.0, -1.0, 0.0]])
    out = canonical_real_part(q)
    assert np.allclose(out, [[0.5, -0.5, -0.5, -0.5], [0.0, 0.6, -0.8, 0.0], [0.0, 0.0, 1.0, 0.0]])
    assert np.allclose(canonical_real_part(-out), out)


def test_dataset_a_flips_signs_at_random_but_not_rotations():
    q = canonical_real_part(Rotation.random(200, random_state=1).as_quat(scalar_first=True))
    flipped = random_sign(q, np.random.default_rng(0))
    signs = np.sign(np.sum(flipped * q, axis=1))
    assert 60 < (signs < 0).sum() < 140
    assert np.allclose(geodesic_deg(flipped, q), 0.0, atol=1e-5)


def test_top_down_grasp_axes_follow_the_convention():
    m = to_rotation(top_down_quaternion(0.3)).as_matrix()
    assert np.allclose(m[:, 2], [0, 0, -1])                      # approach straight down
    assert np.allclose(m[:, 1], [np.cos(0.3), np.sin(0.3), 0])    # closing axis
    assert np.allclose(np.cross(m[:, 1], m[:, 2]), m[:, 0])       # x = y × z


@settings(max_examples=40)
@given(angles, st.sampled_from([0, 2, 4]))
def test_canonical_grasp_is_equivalent_idempotent_and_in_range(yaw, order):
    q = top_down_quaternion(yaw)
    c = canonical_grasp(q, order)
    assert symmetric_error_deg(c, q, order)[0] < 1e-4
    assert np.allclose(canonical_grasp(c, order), c, atol=1e-9)
    half = {0: 1e-6, 2: np.pi / 2, 4: np.pi / 4}[order]
    assert -half - 1e-9 <= closing_yaw(c) < half + 1e-9
    assert c[0] >= 0


def test_box_grasp_closes_across_its_narrow_side():
    box = get_object("box")   # 0.12 x 0.09: narrow along local y
    label = annotate(Placement(box, 0.3, 0.05, 0.4))
    m = to_rotation(label.quaternion_wxyz).as_matrix()
    local_y = np.array([-np.sin(0.4), np.cos(0.4), 0.0])
    assert abs(abs(m[:, 1] @ local_y) - 1) < 1e-9
    assert np.allclose(label.position_m, [0.3, 0.05, 0.06 - 0.03])   # a low box: half its height below the top
    assert label.yaw_order == 2


def test_round_objects_take_the_canonical_yaw_and_square_blocks_order_four():
    for name in ("ball", "bottle", "paper_cup"):
        a = annotate(Placement(get_object(name), 0.25, 0.0, 1.0))
        b = annotate(Placement(get_object(name), 0.25, 0.0, -2.0))
        assert np.allclose(a.quaternion_wxyz, b.quaternion_wxyz) and a.yaw_order == 0
        assert abs(closing_yaw(a.quaternion_wxyz)) < 1e-9
    block = annotate(Placement(get_object("wooden_block"), 0.3, 0.0, np.radians(80)))
    assert block.yaw_order == 4
    assert np.isclose(np.degrees(closing_yaw(block.quaternion_wxyz)), -10.0)


def test_symmetric_error_counts_the_jaw_flip_as_correct():
    q = top_down_quaternion(0.2)
    flipped = quat_multiply(q, [0, 0, 0, 1])
    assert geodesic_deg(flipped, q) > 179
    assert symmetric_error_deg(flipped, q, 2)[0] < 1e-4
    tilted = (Rotation.from_euler("x", 10, degrees=True) * to_rotation(q)).as_quat(scalar_first=True)
    assert np.isclose(symmetric_error_deg(tilted, q, 0)[0], 10.0, atol=1e-6)
    assert equivalent_grasps(q, 4).shape == (8, 4)
