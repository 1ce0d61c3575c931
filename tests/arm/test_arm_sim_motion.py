"""Simulated Lite 6: straight lines at the commanded speed in simulated time, workspace refusals, stops."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gripsense.arm import ArmError, Pose, UnsafeMotionError, open_arm
from gripsense.arm.profile import trapezoid_duration, trapezoid_progress
from gripsense.arm.sim import SimulatedLite6
from gripsense.config import load_cell

CELL = load_cell()


@pytest.fixture
def arm():
    a = SimulatedLite6.from_cell(CELL)
    a.connect()
    a.select_tool("parallel")
    yield a
    a.close()


def test_trapezoid_profile():
    # 0.2 m at 0.1 m/s, 0.5 m/s^2: 0.2 s ramps (0.01 m each), 1.8 s cruise.
    assert trapezoid_duration(0.2, 0.1, 0.5) == pytest.approx(2.2)
    assert trapezoid_progress(0.2, 0.2, 0.1, 0.5) == pytest.approx(0.01)
    assert trapezoid_progress(1.1, 0.2, 0.1, 0.5) == pytest.approx(0.1)
    # Too short to reach full speed: a triangle.
    assert trapezoid_duration(0.004, 0.1, 0.5) == pytest.approx(2 * np.sqrt(0.004 / 0.5))


def test_move_linear_is_straight_and_takes_the_profile_time(arm):
    start = arm.get_pose()
    target = Pose.from_rpy_deg([0.30, 0.08, 0.06], [180, 0, 25])
    t0 = arm.time_s()
    arm.move_linear(target, 0.1, 0.5)
    assert max(arm.get_pose().distance_to(target)) < 1e-4
    length = np.linalg.norm(target.position_m - start.position_m)
    assert arm.time_s() - t0 == pytest.approx(trapezoid_duration(length, 0.1, 0.5), rel=1e-9)
    # Every logged TCP position lies on the segment.
    d = (target.position_m - start.position_m) / length
    for s in arm.trajectory[1:]:
        off = s.tcp.position_m - start.position_m
        assert np.linalg.norm(off - (off @ d) * d) < 1e-4
    speeds = [np.linalg.norm(b.tcp.position_m - a.tcp.position_m) / (b.t_s - a.t_s)
              for a, b in zip(arm.trajectory[1:], arm.trajectory[2:]) if b.t_s > a.t_s]
    assert max(speeds) <= 0.1 * 1.001


def test_refuses_poses_outside_the_workspace_before_moving(arm):
    before = arm.get_joints()
    with pytest.raises(UnsafeMotionError, match="the TCP is outside the workspace box .*x = 0.600"):
        arm.move_linear(Pose.from_rpy_deg([0.60, 0.0, 0.1], [180, 0, 0]))
    with pytest.raises(UnsafeMotionError, match="closer to the table than the clearance"):
        arm.move_linear(Pose.from_rpy_deg([0.30, 0.0, 0.002], [180, 0, 0]))
    np.testing.assert_array_equal(arm.get_joints(), before)
    assert [c for c, _ in arm.commands if c.startswith("move")] == []


def test_refuses_a_joint_move_that_sweeps_through_the_table(arm):
    # J2 far forward puts the wrist into the table on the way.
    with pytest.raises(UnsafeMotionError, match="refused joint move"):
        arm.move_joints(np.radians([0, 100, 40, 0, 60, 0]))


def test_move_linear_until_stops_when_the_condition_holds(arm):
    arm.move_linear(Pose.from_rpy_deg([0.28, 0.0, 0.10], [180, 0, 0]))
    surface_z = 0.062
    stopped = arm.move_linear_until(Pose.from_rpy_deg([0.28, 0.0, 0.03], [180, 0, 0]), 0.01,
                                    lambda: arm.get_pose().position_m[2] <= surface_z, poll_s=0.02)
    assert stopped
    # It stops within one poll period of travel past the surface.
    z = arm.get_pose().position_m[2]
    assert surface_z - 0.01 * 0.02 - 1e-6 <= z <= surface_z + 1e-9
    assert ("stop", None) in arm.commands


def test_not_connected_is_a_clear_error():
    a = open_arm(CELL)
    with pytest.raises(ArmError, match="not connected; call connect"):
        a.get_pose()


def test_unknown_tool(arm):
    with pytest.raises(UnsafeMotionError, match="no tool 'hook'"):
        arm.select_tool("hook")


@settings(max_examples=15)
@given(st.floats(-0.5, 0.6), st.floats(-0.5, 0.5), st.floats(-0.1, 0.6))
def test_every_commanded_pose_lies_inside_the_workspace(x, y, z):
    """Property: whatever is asked, every pose the simulated controller passes through is inside."""
    a = SimulatedLite6.from_cell(CELL)
    a.connect()
    a.select_tool("vacuum")
    try:
        a.move_linear(Pose.from_rpy_deg([x, y, z], [180, 0, 0]), 0.2)
    except (UnsafeMotionError, ArmError):
        pass
    ws = CELL.workspace
    for s in a.trajectory:
        tcp = a.tools[s.tool].tcp_pose()
        assert ws.contains(s.tcp.position_m, tol_m=1e-6)
        assert ws.contains((s.tcp @ tcp.inverse()).position_m, tol_m=1e-6)
        assert s.tcp.position_m[2] >= ws.table_clearance_m - 1e-6


def test_observers_follow_the_arm_on_its_clock(arm):
    seen = []
    arm.observers.append(lambda s: seen.append((s.t_s, s.tcp.position_m[2])))
    start_z = arm.get_pose().position_m[2]
    arm.move_linear(arm.get_pose().translated([0, 0, -0.05]), 0.05, 0.5)
    arm.sleep(0.5)
    times = [t for t, _ in seen]
    assert all(b >= a for a, b in zip(times, times[1:])) and times[-1] == pytest.approx(arm.time_s())
    assert seen[-1][1] == pytest.approx(start_z - 0.05, abs=1e-6)
