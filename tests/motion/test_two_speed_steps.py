"""Two-speed straight steps: only the part of a slow step near a contact goes slowly, on the checked line."""

import copy
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gripsense.arm import Pose
from gripsense.arm.sim import SimulatedLite6
from gripsense.config import example_cell_text, load_cell, parse_cell
from gripsense.motion import execute_plan, plan_pick
from gripsense.motion.planner import step_moves

EXAMPLE = load_cell()
GOLDEN = json.loads((Path(__file__).parent / "data" / "example_plans.json").read_text())
SLOW = {"approach_slow_m": 0.03, "lift_slow_m": 0.02, "setdown_slow_m": 0.03, "retreat_slow_m": 0.025}
# step name -> (its key, the end kept slow)
SLOW_STEPS = {"grasp": ("approach_slow_m", "end"), "lift": ("lift_slow_m", "start"),
              "place": ("setdown_slow_m", "end"), "retreat": ("retreat_slow_m", "start")}
GRASP = Pose.from_rpy_deg([0.28, 0.05, 0.03], [180, 0, 20])


def _cell(**motion):
    data = copy.deepcopy(tomllib.loads(example_cell_text()))
    data["arm"]["speed_m_s"] = 0.25
    data["motion"].update(motion)
    return parse_cell(data)


def _recording_arm(cell):
    """The simulated Lite 6, keeping every straight move it is sent as (target, speed) in `lines`."""
    arm = SimulatedLite6.from_cell(cell)
    arm.lines = []
    move = arm.move_linear

    def move_linear(pose, speed_m_s=None, accel_m_s2=None, wait=True):
        arm.lines.append((pose, speed_m_s))
        return move(pose, speed_m_s, accel_m_s2, wait)

    arm.move_linear = move_linear
    return arm


def _run(cell, plan):
    arm = _recording_arm(cell)
    with arm:
        report = execute_plan(arm, plan, cell, grasp=lambda: True, release=lambda: None)
    assert report.outcome == "placed"
    return arm.lines


def _off_line(start, end, p):
    """Distance of point p from the segment start-end, and how far along it p is (m)."""
    d = end - start
    u = d / np.linalg.norm(d)
    along = float((p - start) @ u)
    return float(np.linalg.norm((p - start) - along * u)), along


def test_two_speed_sub_moves_lie_on_the_checked_line_with_the_configured_slow_length():
    cell = _cell(**SLOW)
    plan = plan_pick(GRASP, "parallel", cell, object_top_z_m=0.06)
    for prev, step in zip(plan.steps, plan.steps[1:]):
        if step.name not in SLOW_STEPS:
            assert step.fast_speed_m_s is None
            continue
        key, end = SLOW_STEPS[step.name]
        assert (step.fast_speed_m_s, step.slow_m, step.slow_at) == (0.25, SLOW[key], end)
        moves = step_moves(prev.pose, step)
        assert len(moves) == 2 and moves[-1][0] is step.pose
        (via, first), (_, second) = moves
        off, along = _off_line(prev.pose.position_m, step.pose.position_m, via.position_m)
        assert off < 1e-12 and via.distance_to(step.pose)[1] < 1e-9     # on the line, the step's orientation
        length = np.linalg.norm(step.pose.position_m - prev.pose.position_m)
        slow_len = along if end == "start" else length - along
        assert slow_len == pytest.approx(SLOW[key], abs=1e-12)
        assert (first, second) == ((cell.motion.slow_speed_m_s, 0.25) if end == "start"
                                   else (0.25, cell.motion.slow_speed_m_s))
    # the arm is sent exactly these sub-moves, in order
    lines = _run(cell, plan)
    sent = [(p.position_m.round(9).tolist(), v) for p, v in lines]
    expected = []
    for prev, step in zip(plan.steps, plan.steps[1:]):
        if step.motion == "linear":
            expected += [(p.position_m.round(9).tolist(), v) for p, v in step_moves(prev.pose, step)]
    assert sent == expected


def test_a_slow_part_longer_than_the_move_keeps_the_move_slow_and_zero_makes_it_fast():
    plan = plan_pick(GRASP, "parallel", _cell(lift_slow_m=0.2, setdown_slow_m=0.0))
    assert plan.step("lift").fast_speed_m_s is None          # 0.2 m of a 0.1 m lift: all of it slowly
    place, before = plan.step("place"), plan.step("transfer")
    assert step_moves(before.pose, place) == [(place.pose, 0.25)]


def test_the_example_cells_plans_are_unchanged():
    for case in GOLDEN:
        grasp = Pose.from_rpy_deg(case["xyz"], case["rpy"])
        plan = plan_pick(grasp, case["tool"], EXAMPLE, object_top_z_m=case["top"]).to_dict()
        for step in plan["steps"]:
            assert (step.pop("fast_speed_m_s"), step.pop("slow_m"), step.pop("slow_at")) == (None, None, None)
        assert plan == case["plan"]


def test_the_example_cell_sends_one_move_per_step_at_its_speed():
    assert all(math.isinf(getattr(EXAMPLE.motion, k)) for k in SLOW)
    plan = plan_pick(GRASP, "parallel", EXAMPLE)
    lines = _run(EXAMPLE, plan)
    assert [(p, v) for p, v in lines] == [(s.pose, s.speed_m_s) for s in plan.steps if s.motion == "linear"]


def test_the_vacuum_lift_from_where_the_cup_stopped_keeps_its_two_speeds():
    cell = _cell(**SLOW)
    grasp = Pose.from_rpy_deg([0.27, 0.02, 0.05], [180, 0, 0])
    plan = plan_pick(grasp, "vacuum", cell)
    assert plan.step("grasp").motion == "until_seal" and plan.step("grasp").fast_speed_m_s is None
    arm = _recording_arm(cell)
    surface = 0.05 - 0.004                 # the seal comes 4 mm past the estimated surface
    sealed_at = []

    def seal_seen():
        sealed = arm.get_pose().position_m[2] <= surface
        if sealed and not sealed_at:
            sealed_at.append(len(arm.lines))
        return sealed

    with arm:
        report = execute_plan(arm, plan, cell, seal_seen=seal_seen)
    assert report.outcome == "placed"
    stop = report.vacuum.stop_pose.position_m
    assert stop[2] < 0.05 - 0.003
    lift = [(p.position_m, v) for p, v in arm.lines[sealed_at[0]:sealed_at[0] + 2]]
    np.testing.assert_allclose(lift[0][0], stop + [0, 0, SLOW["lift_slow_m"]], atol=1e-9)
    np.testing.assert_allclose(lift[1][0], stop + [0, 0, cell.motion.lift_height_m], atol=1e-9)
    assert [v for _, v in lift] == [cell.motion.slow_speed_m_s, 0.25]


def test_to_dict_has_the_two_speed_fields():
    d = plan_pick(GRASP, "parallel", _cell(**SLOW)).step("place").to_dict()
    assert (d["speed_m_s"], d["fast_speed_m_s"], d["slow_m"], d["slow_at"]) == (0.02, 0.25, 0.03, "end")


def test_the_world_arms_whole_plan_trajectory_follows_the_sub_moves():
    from gripsense.world.arm import Lite6Trajectories, flange_matrices
    cell = _cell(**SLOW)
    plan = plan_pick(GRASP, "parallel", cell)
    two = Lite6Trajectories(cell, "parallel").from_plan(plan)
    one = Lite6Trajectories(_cell(), "parallel").from_plan(plan_pick(GRASP, "parallel", _cell()))
    assert two.duration_s < one.duration_s - 2.0          # four slow steps, most of each at 0.25 m/s
    F = flange_matrices(two.q_rad)
    tcp = F[:, :3, :3] @ cell.tool("parallel").tcp_pose().position_m + F[:, :3, 3]
    place = plan.step("place")
    via = step_moves(plan.step("transfer").pose, place)[0][0].position_m
    k = int(np.argmin(np.linalg.norm(tcp - via, axis=1)))
    assert np.linalg.norm(tcp[k] - via) < 5e-4
    assert np.linalg.norm(tcp[k + 1] - tcp[k - 1]) / (2 * two.dt_s) < 0.005   # it stops at the cut, as the arm does


def test_the_vertical_physics_follows_a_two_speed_lift_at_its_fast_speed():
    from types import SimpleNamespace

    from gripsense.pipeline.rig import SimRig
    cell = _cell(**SLOW)
    plan = plan_pick(GRASP, "parallel", cell)
    moves = []
    rig = SimpleNamespace(world=SimpleNamespace(move_gripper=lambda dz, speed_m_s, accel_m_s2: moves.append((dz, speed_m_s))),
                          arm=SimpleNamespace(get_pose=lambda: plan.step("grasp").pose), cell=cell)
    SimRig.before_step(rig, plan.step("lift"), True)
    assert moves == [(pytest.approx(cell.motion.lift_height_m), 0.25)]      # not the slow part's 0.02 m/s


def test_the_set_down_stays_slow_over_the_support_height_it_was_lifted_from():
    """An object set down as if lifted from a support `object_base_z_m` high meets the table that
    much before the set-down's end if the support was misread: that part is slow too."""
    cell = _cell(**SLOW)
    high = Pose.from_rpy_deg([0.28, 0.05, 0.09], [180, 0, 20])        # 4 cm above a 5 cm pile
    on_table = plan_pick(high, "parallel", cell).step("place")
    on_pile = plan_pick(high, "parallel", cell, object_base_z_m=0.05).step("place")
    assert on_table.slow_m == pytest.approx(0.03)
    assert on_pile.slow_m == pytest.approx(0.03 + 0.05)
