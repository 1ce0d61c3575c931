"""Pick planning and execution: the paper's sequence, refusals that name the pose, the vacuum approach."""

import copy
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gripsense.arm import Pose
from gripsense.arm.sim import SimulatedLite6
from gripsense.config import example_cell_text, load_cell, parse_cell
from gripsense.motion import PlanError, execute_plan, plan_pick, vacuum_approach

CELL = load_cell()
SEQUENCE = ["initial", "waypoint", "pre-grasp", "grasp", "lift", "transfer", "place", "retreat", "initial"]


def _cell(**overrides):
    data = tomllib.loads(example_cell_text())
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        section, key = dotted.split(".")
        data[section][key] = value
    return parse_cell(data)


class VacuumCupPressure:
    """Our own pressure source: gauge pressure at the cup from how far its lip is pressed onto a
    flat surface at `surface_z_m` (a stand-in for the firmware's XGZP6847 reading)."""

    def __init__(self, arm, surface_z_m, seal_compression_m=0.002, sealed_kpa=-75.0, open_kpa=-3.0):
        self.arm, self.surface_z_m = arm, surface_z_m
        self.seal_compression_m, self.sealed_kpa, self.open_kpa = seal_compression_m, sealed_kpa, open_kpa
        self.readings = []

    def kpa(self):
        pressed = self.surface_z_m - self.arm.get_pose().position_m[2]
        value = self.open_kpa if not self.arm.get_vacuum() else (
            self.sealed_kpa if pressed >= self.seal_compression_m else self.open_kpa)
        self.readings.append(value)
        return value

    def seal_seen(self):
        return self.kpa() <= CELL.vacuum.seal_kpa


def test_parallel_plan_has_the_papers_sequence_and_geometry():
    grasp = Pose.from_rpy_deg([0.28, 0.05, 0.03], [180, 0, 20])
    plan = plan_pick(grasp, "parallel", CELL)
    assert plan.names == SEQUENCE
    pre = plan.step("pre-grasp").pose
    # Pre-grasp stands off along the tool's approach axis (tool z, pointing down here).
    np.testing.assert_allclose(pre.position_m, grasp.position_m + [0, 0, CELL.motion.pregrasp_offset_m], atol=1e-12)
    np.testing.assert_allclose(plan.step("lift").pose.position_m, grasp.position_m + [0, 0, CELL.motion.lift_height_m])
    place = plan.step("place").pose
    np.testing.assert_allclose(place.position_m[:2], CELL.place.position_m[:2])
    assert place.position_m[2] == pytest.approx(0.03 + CELL.place.release_clearance_m)
    for s in plan.steps[1:-1]:
        assert s.pose.distance_to(grasp)[1] < 1e-9  # the tool keeps the grasp orientation after the waypoint
    assert plan.checked_poses > 50


def test_a_clearing_lift_rises_straight_to_the_carry_height_before_it_moves_across():
    # A bottle gripped 11 cm up hangs 11 cm under the TCP: carried at 0.26 m it clears a block
    # standing beside it, but only once there. The lift of lift_height_m ended at 0.21 m, and the
    # transfer rose on the diagonal from there, sweeping the block (clearing bench seed 1 scene 2).
    from dataclasses import replace
    cell = replace(CELL, motion=replace(CELL.motion, transfer_height_m=0.26))
    grasp = Pose.from_rpy_deg([0.28, 0.05, 0.11], [180, 0, 20])
    plain = plan_pick(grasp, "parallel", cell)
    np.testing.assert_allclose(plain.step("lift").pose.position_m, grasp.position_m + [0, 0, cell.motion.lift_height_m])
    plan = plan_pick(grasp, "parallel", cell, lift_to_carry=True)
    assert plan.names == SEQUENCE
    lift, transfer = plan.step("lift").pose, plan.step("transfer").pose
    np.testing.assert_allclose(lift.position_m, [0.28, 0.05, 0.26], atol=1e-12)       # straight up over the grasp
    assert transfer.position_m[2] == pytest.approx(lift.position_m[2])                  # then level across


def test_the_jaws_retreat_past_a_tall_objects_top_before_the_move_home():
    # A bottle gripped 111 mm above its base with its cap at 210 mm: the cell's 80 mm retreat leaves
    # the finger tips (25 mm below the TCP) around its neck, and the joint move home sweeps them
    # sideways through it. The retreat grows until the tips clear the top by 20 mm.
    from gripsense.motion.planner import FINGER_TIP_BELOW_TCP_M, RETREAT_TOP_CLEARANCE_M
    grasp = Pose.from_rpy_deg([0.28, 0.05, 0.111], [180, 0, 20])
    plain = plan_pick(grasp, "parallel", CELL)
    tall = plan_pick(grasp, "parallel", CELL, object_top_z_m=0.21)
    place, retreat = tall.step("place").pose.position_m, tall.step("retreat").pose.position_m
    tips = retreat[2] - FINGER_TIP_BELOW_TCP_M
    top_at_place = 0.21 - 0.111 + place[2]               # the object stands at the place as it was gripped
    assert tips == pytest.approx(top_at_place + RETREAT_TOP_CLEARANCE_M, abs=1e-9)
    assert retreat[2] - place[2] > CELL.motion.retreat_offset_m
    assert plain.step("retreat").pose.position_m[2] - place[2] == pytest.approx(CELL.motion.retreat_offset_m)
    assert any("retreat" in n for n in tall.notes)
    # a low object keeps the cell's retreat; the vacuum cup lifts off the top and keeps it too
    low = plan_pick(grasp, "parallel", CELL, object_top_z_m=0.12)
    assert low.step("retreat").pose.position_m[2] - low.step("place").pose.position_m[2] == \
        pytest.approx(CELL.motion.retreat_offset_m)
    cup = plan_pick(Pose.from_rpy_deg([0.28, 0.05, 0.21], [180, 0, 20]), "vacuum", CELL, object_top_z_m=0.21)
    assert cup.step("retreat").pose.position_m[2] - cup.step("place").pose.position_m[2] == \
        pytest.approx(CELL.motion.retreat_offset_m)


def test_tilted_grasp_pregrasp_lies_on_the_approach_axis():
    grasp = Pose.from_rpy_deg([0.27, -0.05, 0.05], [165, 10, 0])
    plan = plan_pick(grasp, "parallel", CELL)
    off = plan.step("pre-grasp").pose.position_m - grasp.position_m
    np.testing.assert_allclose(off, -grasp.axis(2) * CELL.motion.pregrasp_offset_m, atol=1e-12)


@pytest.mark.parametrize("grasp, tool, cell, pose, reason", [
    (Pose.from_rpy_deg([0.40, 0.0, 0.03], [180, 0, 0]), "parallel", CELL, "grasp", "outside the pick area"),
    (Pose.from_rpy_deg([0.28, 0.0, 0.002], [180, 0, 0]), "parallel", CELL, "grasp", "closer to the table"),
    (Pose.from_rpy_deg([0.28, 0.0, 0.03], [90, 0, 0]), "parallel", CELL, "grasp", "not downwards"),
    (Pose.from_rpy_deg([0.28, 0.0, 0.03], [180, 0, 0]), "parallel", _cell(**{"motion.transfer_height_m": 0.5}),
     "transfer", "is outside the workspace box .*above the maximum"),
    (Pose.from_rpy_deg([0.28, 0.0, 0.03], [180, 0, 0]), "vacuum",
     _cell(**{"workspace.x_m": [-0.8, 0.8], "workspace.y_m": [-0.8, 0.8], "place.position_m": [0.05, 0.6, 0.0]}),
     "transfer", "cannot be reached"),
])
def test_planner_refuses_unsafe_or_unreachable_plans_naming_the_pose(grasp, tool, cell, pose, reason):
    with pytest.raises(PlanError, match=reason) as info:
        plan_pick(grasp, tool, cell)
    assert info.value.pose == pose
    assert f"'{pose}'" in str(info.value)


def test_unknown_tool_is_a_config_error():
    with pytest.raises(Exception, match="no tool 'gripper2'"):
        plan_pick(Pose.from_rpy_deg([0.28, 0.0, 0.03], [180, 0, 0]), "gripper2", CELL)


def test_parallel_execution_calls_the_gripper_and_returns_home():
    grasp = Pose.from_rpy_deg([0.25, -0.08, 0.04], [180, 0, -30])
    plan = plan_pick(grasp, "parallel", CELL)
    arm = SimulatedLite6.from_cell(CELL)
    events = []
    with arm:
        report = execute_plan(arm, plan, CELL, grasp=lambda: events.append(("grasp", arm.get_pose())) or True,
                              release=lambda: events.append(("release", arm.get_pose())))
    assert report.outcome == "placed"
    assert [n for n, _, _ in report.reached] == SEQUENCE
    assert [e for e, _ in events] == ["grasp", "release"]
    assert max(events[0][1].distance_to(grasp)) < 1e-4
    assert max(events[1][1].distance_to(plan.step("place").pose)) < 1e-4
    times = [t for _, t, _ in report.reached]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_no_grip_backs_out_to_initial():
    plan = plan_pick(Pose.from_rpy_deg([0.28, 0.0, 0.03], [180, 0, 0]), "parallel", CELL)
    arm = SimulatedLite6.from_cell(CELL)
    with arm:
        report = execute_plan(arm, plan, CELL, grasp=lambda: False, release=lambda: None)
        assert report.outcome == "no grasp"
        assert [n for n, _, _ in report.reached][-2:] == ["pre-grasp", "initial"]
        np.testing.assert_allclose(arm.get_joints(), plan.steps[0].joints_rad, atol=1e-12)


def test_vacuum_approach_stops_at_the_seal():
    surface_z = 0.045
    arm = SimulatedLite6.from_cell(CELL)
    with arm:
        arm.select_tool("vacuum")
        arm.move_linear(Pose.from_rpy_deg([0.3, 0.0, surface_z + 0.05], [180, 0, 0]))
        cup = VacuumCupPressure(arm, surface_z)
        deepest = Pose.from_rpy_deg([0.3, 0.0, surface_z - CELL.vacuum.max_extra_depth_m], [180, 0, 0])
        result = vacuum_approach(arm, deepest, cup.seal_seen, CELL.vacuum)
    assert result.sealed
    z = result.stop_pose.position_m[2]
    step = CELL.vacuum.approach_speed_m_s * CELL.vacuum.poll_s
    # Stopped within one poll of travel after the lip was pressed 2 mm.
    assert surface_z - 0.002 - step - 1e-9 <= z <= surface_z - 0.002 + 1e-9
    assert result.depth_m == pytest.approx(0.05 + surface_z - z, abs=1e-6)
    assert cup.readings[-1] <= -60.0 and min(cup.readings[:-1]) > -60.0


@settings(max_examples=6)
@given(st.floats(0.22, 0.33), st.floats(-0.09, 0.09), st.floats(0.01, 0.06), st.floats(-90, 90))
def test_vacuum_pick_executes_inside_the_workspace(x, y, top_z, yaw):
    grasp = Pose.from_rpy_deg([x, y, top_z], [180, 0, yaw])
    plan = plan_pick(grasp, "vacuum", CELL)
    arm = SimulatedLite6.from_cell(CELL)
    with arm:
        cup = VacuumCupPressure(arm, top_z)
        report = execute_plan(arm, plan, CELL, seal_seen=cup.seal_seen)
        assert report.outcome == "placed"
        assert report.vacuum.sealed and not arm.get_vacuum()
    lift = [p for n, _, p in report.reached if n == "lift"][0]
    np.testing.assert_allclose(lift.position_m, report.vacuum.stop_pose.position_m + [0, 0, CELL.motion.lift_height_m],
                               atol=1e-4)
    ws = CELL.workspace
    for s in arm.trajectory:
        tcp = arm.tools[s.tool].tcp_pose()
        assert ws.violation(s.tcp.position_m, tol_m=1e-6) is None
        assert ws.violation((s.tcp @ tcp.inverse()).position_m, tol_m=1e-6) is None


@pytest.mark.parametrize("surface_error_m", [0.007, -0.003])
def test_the_vacuum_set_down_moves_with_where_the_cup_sealed(surface_error_m):
    """The object hangs from where the cup met it: a top 7 mm above the cloud's (the bench's height
    error) seals 7 mm early, and set down from the planned grasp it would be pressed 7 mm into the
    table at the place (bench seed 1 scene 42: a box crushed, seals broken); 3 mm below, dropped."""
    seen_top = 0.04
    grasp = Pose.from_rpy_deg([0.28, 0.0, seen_top], [180, 0, 30])
    plan = plan_pick(grasp, "vacuum", CELL)
    arm = SimulatedLite6.from_cell(CELL)
    with arm:
        cup = VacuumCupPressure(arm, seen_top + surface_error_m)
        report = execute_plan(arm, plan, CELL, seal_seen=cup.seal_seen)
    assert report.outcome == "placed"
    dz = report.vacuum.stop_pose.position_m[2] - grasp.position_m[2]
    assert dz == pytest.approx(surface_error_m - 0.002, abs=0.0015)    # the lip pressed 2 mm to seal
    reached = {n: p for n, _, p in report.reached}
    for name in ("transfer", "place", "retreat"):
        np.testing.assert_allclose(reached[name].position_m, plan.step(name).pose.position_m + [0, 0, dz], atol=1e-4)
    ws = CELL.workspace
    for s in arm.trajectory:
        assert ws.violation(s.tcp.position_m, tol_m=1e-6) is None


def test_vacuum_without_seal_stops_at_max_depth_and_backs_out():
    grasp = Pose.from_rpy_deg([0.28, 0.0, 0.04], [180, 0, 0])
    plan = plan_pick(grasp, "vacuum", CELL)
    arm = SimulatedLite6.from_cell(CELL)
    with arm:
        cup = VacuumCupPressure(arm, surface_z_m=0.0)  # the object is not where perception said
        report = execute_plan(arm, plan, CELL, seal_seen=cup.seal_seen)
        assert report.outcome == "no seal"
        assert not arm.get_vacuum()
        assert report.vacuum.stop_pose.position_m[2] == pytest.approx(0.04 - CELL.vacuum.max_extra_depth_m, abs=1e-6)
        np.testing.assert_allclose(arm.get_joints(), plan.steps[0].joints_rad, atol=1e-12)


@settings(max_examples=15)
@given(st.floats(0.1, 0.45), st.floats(-0.2, 0.2), st.floats(-0.01, 0.3), st.floats(120, 240), st.floats(-40, 40),
       st.floats(-180, 180), st.sampled_from(["parallel", "vacuum"]))
def test_any_grasp_gives_a_safe_plan_or_a_named_refusal(x, y, z, roll, pitch, yaw, tool):
    """Property: a plan is either refused with the failing pose named, or every pose in it is safe and reachable."""
    from gripsense.arm import kinematics
    from gripsense.arm.safety import pose_violation
    grasp = Pose.from_rpy_deg([x, y, z], [roll, pitch, yaw])
    try:
        plan = plan_pick(grasp, tool, CELL)
    except PlanError as exc:
        assert exc.pose in SEQUENCE and f"'{exc.pose}'" in str(exc)
        return
    tcp = CELL.tool(tool).tcp_pose()
    for step in plan.steps:
        assert pose_violation(step.pose, step.pose @ tcp.inverse(), CELL.workspace) is None
        assert kinematics.joints_within_limits(step.joints_rad)
        assert max(kinematics.forward_kinematics(step.joints_rad, tcp).distance_to(step.pose)) < 1e-3


def test_symmetry_rescues_a_grasp_the_joint_limits_refuse():
    from gripsense.motion.planner import plan_pick_exact
    # Find a yaw whose exact grasp is refused but whose 180-degree twin is planned.
    cell = _cell(**{"motion.transfer_height_m": 0.2})
    rescued = None
    for yaw in range(-180, 180, 15):
        grasp = Pose.from_rpy_deg([0.30, 0.08, 0.03], [150, 0, yaw])
        try:
            plan_pick_exact(grasp, "parallel", cell)
        except PlanError:
            try:
                rescued = (grasp, plan_pick(grasp, "parallel", cell))
                break
            except PlanError:
                continue
    assert rescued is not None, "no grasp in the sweep needed the symmetric twin"
    grasp, plan = rescued
    turned = plan.step("grasp").pose
    assert np.allclose(turned.position_m, grasp.position_m)
    assert np.allclose(turned.axis(2), grasp.axis(2), atol=1e-9)          # same approach
    assert np.allclose(turned.axis(1), -grasp.axis(1), atol=1e-9)         # closing axis reversed
    assert any("turned 180 deg" in n for n in plan.notes)
    with pytest.raises(PlanError):
        plan_pick(grasp, "parallel", cell, use_symmetry=False)


def test_a_waypoint_out_of_reach_is_lowered_towards_the_pregrasp_and_no_lower():
    """Bench scene 2's box: a cup grasp tilted 21 deg at the clearing pick area's far edge; the
    arm does not reach the cell's 25 cm waypoint over it, but 23 cm, above the pre-grasp, it does."""
    from scipy.spatial.transform import Rotation
    from gripsense.arm import kinematics
    from gripsense.clearing.rig import attempt_cell
    from gripsense.clearing.scene import clearing_cell_path
    cell = attempt_cell(load_cell(clearing_cell_path()), (0.15, 0.25, 0.0))
    grasp = Pose(np.array([0.34, -0.03, 0.08]), Rotation.from_euler("xyz", [176.29, -21.14, -136.40], degrees=True))
    tcp = cell.tool("vacuum").tcp_pose()
    high = Pose(np.array([0.34, -0.03, cell.motion.waypoint_height_m]), grasp.rotation)
    pregrasp = grasp.translated(-grasp.axis(2) * cell.motion.pregrasp_offset_m)
    with pytest.raises(kinematics.UnreachableError):
        kinematics.inverse_kinematics(Pose(np.r_[pregrasp.position_m[:2], cell.motion.waypoint_height_m], grasp.rotation),
                                      tcp, seed_rad=np.radians(cell.arm.initial_joints_deg))
    plan = plan_pick(grasp, "vacuum", cell, place_position_m=(0.15, 0.25, 0.0), object_top_z_m=0.08)
    steps = {s.name: s for s in plan.steps}
    assert pregrasp.position_m[2] <= steps["waypoint"].pose.position_m[2] < high.position_m[2]
    assert np.allclose(steps["waypoint"].pose.position_m[:2], steps["pre-grasp"].pose.position_m[:2])
    assert any("waypoint lowered" in n for n in plan.notes)
    # a grasp the arm reaches the cell's waypoint over keeps it
    near = plan_pick(Pose(np.array([0.25, 0.0, 0.08]), grasp.rotation), "vacuum", cell,
                     place_position_m=(0.15, 0.25, 0.0), object_top_z_m=0.08)
    assert next(s for s in near.steps if s.name == "waypoint").pose.position_m[2] == pytest.approx(
        cell.motion.waypoint_height_m)
    assert not any("waypoint lowered" in n for n in near.notes)
