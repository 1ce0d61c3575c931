"""Pose conversions at the SDK edge, Lite 6 forward kinematics, and FK/IK round trips across the workspace."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gripsense.arm import kinematics
from gripsense.arm.pose import Pose
from gripsense.errors import InputError


def test_xarm_pose_round_trip_and_units():
    p = Pose.from_xarm([300.0, -50.0, 120.0, 180.0, 0.0, 30.0])
    np.testing.assert_allclose(p.position_m, [0.3, -0.05, 0.12])
    # Fixed-axis XYZ as the SDK defines it: R = Rz(yaw) Ry(pitch) Rx(roll).
    expected = Rotation.from_euler("z", 30, degrees=True) * Rotation.from_euler("x", 180, degrees=True)
    assert (p.rotation.inv() * expected).magnitude() < 1e-12
    back = Pose.from_xarm(p.to_xarm())
    assert max(p.distance_to(back)) < 1e-12


@given(st.lists(st.floats(-170, 170), min_size=3, max_size=3), st.floats(-80, 80))
def test_rpy_round_trip_any_orientation(rpy, pitch):
    rpy[1] = pitch
    p = Pose.from_xarm([1.0, 2.0, 3.0, *rpy])
    q = Pose.from_xarm(p.to_xarm())
    assert p.distance_to(q)[1] < 1e-9


def test_quaternion_wxyz_order_and_normalisation():
    # 90 deg about z: w = x = cos/sin(45 deg) in (w, x, y, z) order.
    # A norm within 1e-3 of 1 (rounded input) is renormalised; farther is refused (issue 13 section 5).
    p = Pose.from_quaternion_wxyz([0, 0, 0], [1.0005 * np.cos(np.pi / 4), 0, 0, 1.0005 * np.sin(np.pi / 4)])
    np.testing.assert_allclose(p.rotation.apply([1, 0, 0]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(p.quaternion_wxyz(), [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)
    with pytest.raises(InputError, match="zero quaternion"):
        Pose.from_quaternion_wxyz([0, 0, 0], [0, 0, 0, 0])
    for scale in (2.0, 5.0, 2e-9, 1.0011):
        with pytest.raises(InputError, match="not 1 .*unit quaternion"):
            Pose.from_quaternion_wxyz([0, 0, 0], [scale * np.cos(np.pi / 4), 0, 0, scale * np.sin(np.pi / 4)])


def test_pose_algebra():
    a = Pose.from_rpy_deg([0.1, 0.2, 0.3], [10, 20, 30])
    b = Pose.from_rpy_deg([-0.05, 0.0, 0.02], [-40, 5, 90])
    np.testing.assert_allclose((a @ b).as_matrix(), a.as_matrix() @ b.as_matrix(), atol=1e-12)
    assert max((a @ a.inverse()).distance_to(Pose.identity())) < 1e-12
    np.testing.assert_allclose(a.apply([0, 0, 0]), a.position_m)


def test_bad_pose_input_is_a_clear_error():
    with pytest.raises(InputError, match="6 finite numbers"):
        Pose.from_xarm([1, 2, 3])
    with pytest.raises(InputError, match="not a rotation"):
        Pose.from_matrix(np.diag([2.0, 1, 1, 1]))


def test_forward_kinematics_at_zero_matches_the_sdk_zero_pose():
    # UFactory: at zero joints the flange is at (87, 0, 154.2) mm pointing down (roll 180).
    flange = kinematics.forward_kinematics(np.zeros(6))
    np.testing.assert_allclose(flange.to_xarm()[:3], [87.0, 0.0, 154.2], atol=1e-9)
    np.testing.assert_allclose(flange.axis(2), [0, 0, -1], atol=1e-12)


def test_forward_kinematics_j1_rotates_about_base_z():
    q = np.zeros(6)
    q[0] = np.pi / 2
    np.testing.assert_allclose(kinematics.forward_kinematics(q).position_m, [0.0, 0.087, 0.1542], atol=1e-9)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, 6) + np.array([0, 0, 1.2, 0, 0, 0])
    tcp = np.array([0.0, 0.0, 0.15])
    j = kinematics._jacobian(q, tcp)
    eps = 1e-7
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        p1 = kinematics.forward_kinematics(q + dq, Pose(tcp, Rotation.identity())).position_m
        p0 = kinematics.forward_kinematics(q - dq, Pose(tcp, Rotation.identity())).position_m
        np.testing.assert_allclose((p1 - p0) / (2 * eps), j[:3, i], atol=1e-6)


# Joint ranges a pick uses, inside the limits and clear of the J5 = 0 wrist singularity.
_Q_LO = np.radians([-150, -100, 20, -150, -110, -150])
_Q_HI = np.radians([150, 100, 250, 150, -10, 150])


@settings(max_examples=40)
@given(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_fk_ik_round_trip(u):
    q = _Q_LO + np.asarray(u) * (_Q_HI - _Q_LO)
    tcp = Pose.from_rpy_deg([0.0, 0.0, 0.175], [0, 0, 0])
    target = kinematics.forward_kinematics(q, tcp)
    sol = kinematics.inverse_kinematics(target, tcp)
    assert kinematics.joints_within_limits(sol.joints_rad)
    reached = kinematics.forward_kinematics(sol.joints_rad, tcp)
    d_pos, d_rot = target.distance_to(reached)
    assert d_pos < 1e-4 and d_rot < 1e-3


@settings(max_examples=25)
@given(st.floats(0.20, 0.35), st.floats(-0.12, 0.12), st.floats(0.01, 0.25), st.floats(-90, 90))
def test_ik_reaches_every_downward_pose_over_the_pick_area(x, y, z, yaw):
    tcp = Pose.from_rpy_deg([0.0, 0.0, 0.175], [0, 0, 0])
    target = Pose.from_rpy_deg([x, y, z], [180, 0, yaw])
    sol = kinematics.inverse_kinematics(target, tcp)
    assert max(target.distance_to(kinematics.forward_kinematics(sol.joints_rad, tcp))) < 1e-3


def test_ik_refuses_out_of_reach_with_the_reason():
    with pytest.raises(kinematics.UnreachableError, match="out of the Lite 6's reach"):
        kinematics.inverse_kinematics(Pose.from_rpy_deg([0.9, 0.0, 0.2], [180, 0, 0]))


def test_joint_limit_violations_named():
    q = np.radians([0, 160, 0, 0, 130, 0])
    bad = kinematics.joint_limit_violations(q)
    assert any(b.startswith("J2 160.0") for b in bad) and any(b.startswith("J5 130.0") for b in bad)


def test_a_wrist_beyond_the_arms_reach_is_refused_at_once_and_no_reachable_pose_is():
    """The clearing loop asks the inverse kinematics of every free place slot; a pose whose wrist
    lies beyond the upper arm and forearm is refused before the 49 least-squares starts."""
    from scipy.spatial.transform import Rotation
    from gripsense.arm import kinematics as k
    from gripsense.arm.pose import Pose
    tcp = Pose(np.array([0.0, 0.0, 0.175]), Rotation.identity())
    far = Pose(np.array([0.62, 0.0, 0.2]), Rotation.from_euler("x", 180.0, degrees=True))
    assert k._beyond_reach_m(far, tcp) > 0.0
    with pytest.raises(k.UnreachableError, match="out of the Lite 6's reach"):
        k.inverse_kinematics(far, tcp)
    rng = np.random.default_rng(3)
    for _ in range(2000):              # every pose the arm reaches is inside the bound
        q = rng.uniform(k.LITE6_JOINT_LIMITS_RAD[:, 0], k.LITE6_JOINT_LIMITS_RAD[:, 1])
        assert k._beyond_reach_m(k.forward_kinematics(q, tcp), tcp) <= 0.0
