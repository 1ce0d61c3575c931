"""The Lite 6 in the MuJoCo world: its chain is the project's FK, its 1 ms setpoints respect the joint limits, unsafe poses are refused, it lifts a gripped bottle."""

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.arm import kinematics
from gripsense.arm.errors import UnsafeMotionError
from gripsense.arm.pose import Pose
from gripsense.arm.profile import trapezoid_duration
from gripsense.camera.synthetic import Placement
from gripsense.config.cell import load_cell
from gripsense.emulator import actuator
from gripsense.motion import plan_pick
from gripsense.objects import get_object
from gripsense.world import World, down_rotation
from gripsense.world.arm import JointTrajectory, Lite6Trajectories, flange_matrices

CELL = load_cell(None)
PICK_XY = (0.28, 0.0)          # inside the cell's pick area


def _arm_world(**kw):
    return World(Placement(get_object("bottle"), *PICK_XY), tcp_pos=(*PICK_XY, 0.08), arm=True, ideal_sensors=True, **kw)


def _down(x, y, z, yaw_deg=0.0) -> Pose:
    return Pose(np.array([x, y, z]), Rotation.from_matrix(down_rotation(math.radians(yaw_deg))))


def _configurations():
    rng = np.random.default_rng(12)
    lo, hi = kinematics.LITE6_JOINT_LIMITS_RAD[:, 0], kinematics.LITE6_JOINT_LIMITS_RAD[:, 1]
    qs = [np.zeros(6), np.radians(CELL.arm.initial_joints_deg), kinematics.LITE6_READY_JOINTS_RAD]
    qs += [rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi)) for _ in range(5)]
    return qs


def test_the_mujoco_chain_is_the_projects_forward_kinematics():
    w = _arm_world()
    tcp = CELL.tool("parallel").tcp_pose()
    for q in _configurations():
        w.arm.set(w.data, q)
        mujoco.mj_kinematics(w.model, w.data)
        for ours, theirs in ((w.flange_pose(), kinematics.forward_kinematics(q)),
                             (w.tcp_pose(), kinematics.forward_kinematics(q, tcp)),
                             (Pose.from_matrix(flange_matrices(q)[0]), kinematics.forward_kinematics(q))):
            d_pos, d_rot = ours.distance_to(theirs)
            assert d_pos < 1e-4 and math.degrees(d_rot) < 0.05, (np.degrees(q).round(1), d_pos, math.degrees(d_rot))
    # and the joints are where the arm was put
    assert np.allclose(w.joints_rad(), _configurations()[-1])
    # the vacuum tool hangs at its own TCP offset (110 mm, not the jaw's 175 mm)
    wv = World(Placement(get_object("box"), *PICK_XY), tool="vacuum", tcp_pos=(*PICK_XY, 0.12), arm=True)
    q = wv.joints_rad()
    d_pos, d_rot = wv.tcp_pose().distance_to(kinematics.forward_kinematics(q, CELL.tool("vacuum").tcp_pose()))
    assert d_pos < 1e-4 and math.degrees(d_rot) < 0.05
    assert np.linalg.norm(wv.tcp_pose().position_m - [*PICK_XY, 0.12]) < 1e-4
    assert wv.flange_pose().position_m[2] == pytest.approx(0.12 + CELL.tool("vacuum").tcp_offset_m[2], abs=1e-4)


def _assert_within_limits(traj: JointTrajectory, planner: Lite6Trajectories):
    v, a = np.abs(traj.velocities()), np.abs(traj.accelerations())
    assert v.max() <= planner.max_speed_rad_s * (1 + 1e-6), v.max()
    assert a.max() <= planner.max_accel_rad_s2 * (1 + 1e-6), a.max()
    assert traj.dt_s == 0.001


def test_a_line_between_two_poses_respects_the_joint_limits_at_every_ms_and_reaches_the_goal():
    planner = Lite6Trajectories(CELL, "parallel")
    start, goal = _down(0.25, -0.08, 0.12), _down(0.33, 0.10, 0.20, yaw_deg=30.0)
    q0 = planner.ik(start)
    length = float(np.linalg.norm(goal.position_m - start.position_m))
    for speed in (0.05, 0.4):          # 0.4 m/s would turn J3 faster than the cell's 30 deg/s
        traj = planner.linear_move(q0, goal, speed_m_s=speed, accel_m_s2=2.0)
        _assert_within_limits(traj, planner)
        nominal = trapezoid_duration(length, speed, 2.0)
        if speed == 0.05:              # only the 25 ms ramps were over the acceleration limit
            assert nominal < traj.duration_s < 1.1 * nominal
        assert np.allclose(traj.q_rad[0], q0)
        F = flange_matrices(traj.q_rad)
        tcp = F[:, :3, :3] @ planner.tcp.position_m + F[:, :3, 3]
        assert np.linalg.norm(tcp[-1] - goal.position_m) < 5e-4
        assert math.degrees(planner.tcp_pose(traj.q_rad[-1]).distance_to(goal)[1]) < 0.05
        # a straight line: every sample within 0.2 mm of the segment (the spline between IK checkpoints)
        ab = goal.position_m - start.position_m
        s = np.clip((tcp - start.position_m) @ ab / (ab @ ab), 0, 1)
        assert np.max(np.linalg.norm(tcp - (start.position_m + s[:, None] * ab), axis=1)) < 2e-4
    # the fast line was slowed down to the joint limits (at 0.4 m/s its 21 cm would take 0.73 s)
    assert traj.duration_s > 3 * nominal
    assert np.abs(traj.velocities()).max() > 0.9 * planner.max_speed_rad_s   # it uses the limit, not less

    # the world follows the setpoints: the TCP ends within 0.5 mm of the goal, the joints at the last setpoint
    w = World(Placement(get_object("bottle"), 0.22, 0.25), joints_rad=q0, arm=True, ideal_sensors=True)
    duration = w.move_arm_to(goal, speed_m_s=0.05)
    steps = 0
    while w.moving:
        w.step()
        steps += 1
    w.step()
    assert steps == round(duration / 0.001)
    assert np.linalg.norm(w.tcp_pose().position_m - goal.position_m) < 5e-4
    assert math.degrees(w.tcp_pose().distance_to(goal)[1]) < 0.05


def test_a_joint_move_and_a_whole_pick_plan_stay_within_the_limits():
    planner = Lite6Trajectories(CELL, "parallel")
    q0 = np.radians(CELL.arm.initial_joints_deg)
    q1 = planner.ik(_down(0.30, 0.05, 0.15, yaw_deg=-20.0), seed_rad=q0)
    traj = planner.joint_move(q0, q1)
    _assert_within_limits(traj, planner)
    assert np.allclose(traj.q_rad[-1], q1)
    # the largest joint's travel at the trapezoid's limits: it takes at least travel / speed
    assert traj.duration_s >= np.max(np.abs(q1 - q0)) / planner.max_speed_rad_s
    plan = plan_pick(_down(0.28, 0.0, 0.08), "parallel", CELL)
    whole = planner.from_plan(plan)
    _assert_within_limits(whole, planner)
    F = flange_matrices(whole.q_rad)
    place = plan.step("place").pose.position_m
    tcp = F[:, :3, :3] @ planner.tcp.position_m + F[:, :3, 3]
    assert np.min(np.linalg.norm(tcp - place, axis=1)) < 5e-4     # it passes through the place pose
    assert np.allclose(whole.q_rad[-1], q0, atol=1e-9)            # and ends at the initial joints


def test_a_pose_outside_the_workspace_is_refused_in_one_line_and_nothing_moves():
    w = _arm_world()
    q = w.joints_rad()
    for bad in (_down(0.60, 0.0, 0.15),          # beyond the workspace's x
                _down(0.28, 0.0, 0.002)):        # TCP under the table clearance
        for motion in ("linear", "joint"):
            with pytest.raises(UnsafeMotionError) as err:
                w.move_arm_to(bad, motion=motion)
            msg = str(err.value)
            assert "\n" not in msg and ("workspace" in msg or "clearance" in msg), msg
            assert not w.moving
    w.run(0.05)
    assert np.allclose(w.joints_rad(), q)
    # a hand-made trajectory that jumps is refused by the same checks (the speed limit)
    jump = JointTrajectory(np.vstack([q, q + [0.01, 0, 0, 0, 0, 0]]), 0.001)
    with pytest.raises(UnsafeMotionError, match="J1 speed"):
        w.follow(jump)
    # the default target stands at the origin, inside the arm's base: refused, not built
    with pytest.raises(UnsafeMotionError, match="workspace"):
        World(get_object("bottle"), arm=True)


def test_with_the_arm_the_gripper_closes_on_a_bottle_and_lifts_it_5cm_along_an_arm_trajectory():
    w = _arm_world()
    contact_deg = math.degrees(actuator.angle_for_gap_rad(2 * get_object("bottle").radius_m))
    pulse = int(round(500 + (contact_deg + 8.0) / 0.09))        # past the band: the servo stalls on it
    w.run(0.6, pulse)
    assert min(w.jaw_normal_n) > 5.0                             # squeezed (stall ~11.6 N per jaw)
    z_obj0, z_tcp0 = w.object_pose()[2, 3], w.tcp_pose().position_m[2]
    duration = w.lift(0.05)
    assert w.moving and duration > 2.5                           # the cell's slow 2 cm/s lift
    rises = []
    while w.moving:
        w.step(pulse)
        rises.append((w.tcp_pose().position_m[2] - z_tcp0, w.object_pose()[2, 3] - z_obj0))
    w.run(0.3, pulse)
    tcp_rise, obj_rise = w.tcp_pose().position_m[2] - z_tcp0, w.object_pose()[2, 3] - z_obj0
    assert tcp_rise == pytest.approx(0.05, abs=5e-4)
    assert obj_rise == pytest.approx(tcp_rise, abs=2e-3)         # the bottle rose with the TCP
    r = np.array(rises)
    assert np.max(np.abs(r[:, 1] - r[:, 0])) < 3e-3               # all the way up, not only at the end
    assert np.allclose(w.tcp_pose().position_m[:2], PICK_XY, atol=5e-4)
    v = w.judge()
    assert v.ok and v.lifted, v.reason
    # no link of the arm touched the bottle or the table on the way
    arm_geoms = {mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in w.names["arm"]}
    assert not any(set(c.geom) & arm_geoms for c in w.data.contact[:w.data.ncon])


def test_the_mocap_world_is_unchanged_without_the_arm():
    w = World(get_object("bottle"), tcp_pos=(0.0, 0.0, 0.08))
    assert w.arm is None and w.names["arm"] == []
    with pytest.raises(Exception, match="arm=True"):
        w.move_arm_to(_down(0.28, 0.0, 0.1))


def test_the_board_in_the_loop_grips_and_lifts_the_bottle_carried_by_the_arm():
    from gripsense.world.board_loop import grip_and_lift
    r = grip_and_lift("bottle", seed=1, hold_s=1.0, arm=True)
    assert r.ok and r.verdict.lifted and not r.verdict.damaged, r.reason
    assert r.rise_m > 0.095                                  # 10 cm up with the TCP
    assert r.tcp_z_m[-1] - r.tcp_z_m[0] > 0.095              # the arm lifted the tool (not a mocap body)
    # the first grip (0.4 N contact, ~2 N per jaw) cannot carry the 0.30 kg bottle: the board compensated
    hold = np.array([ph == "hold" for ph in r.phase])
    assert r.compensations and hold.sum() == 1000 and r.jaw_normal_n[hold].min() > 10.0


@pytest.mark.parametrize("clearing", [False, True])
def test_a_line_that_is_mostly_a_turn_is_slowed_to_the_joint_limits(clearing):
    """The tool turned on the spot (or nearly) is timed by its turn: slowing the line must slow the
    turn too. Before, a 60 deg turn of the tool in place could not be timed on either cell."""
    from gripsense.clearing.scene import clearing_cell_path
    planner = Lite6Trajectories(load_cell(clearing_cell_path() if clearing else None), "parallel")
    q0 = planner.ik(_down(0.25, 0.0, 0.20))
    for goal in (_down(0.25, 0.0, 0.20, yaw_deg=60.0), _down(0.25, 0.0, 0.25, yaw_deg=120.0)):
        traj = planner.linear_move(q0, goal)
        _assert_within_limits(traj, planner)
        assert math.degrees(planner.tcp_pose(traj.q_rad[-1]).distance_to(goal)[1]) < 0.05
