"""Stage times of a pick whose slow steps have two speeds: each step is still one stage, the stages add up."""

import copy
import tomllib

import numpy as np
import pytest

from gripsense.arm import Pose
from gripsense.arm.profile import trapezoid_duration
from gripsense.arm.sim import SimulatedLite6
from gripsense.clearing.timing import TimedProgress, stage_times
from gripsense.config import example_cell_text, parse_cell
from gripsense.motion import execute_plan, plan_pick
from gripsense.motion.planner import step_moves

GRASP = Pose.from_rpy_deg([0.28, 0.05, 0.03], [180, 0, 20])


def _cell(**motion):
    data = copy.deepcopy(tomllib.loads(example_cell_text()))
    data["arm"].update(speed_m_s=0.25, accel_m_s2=1.0)
    data["motion"].update(slow_speed_m_s=0.05, **motion)
    return parse_cell(data)


def _stages(cell):
    plan = plan_pick(GRASP, "parallel", cell)
    arm = SimulatedLite6.from_cell(cell)
    with arm:
        progress = TimedProgress(arm.time_s)
        t0 = arm.time_s()
        report = execute_plan(arm, plan, cell, grasp=lambda: True, release=lambda: None, progress=progress)
        t1 = arm.time_s()
    assert report.outcome == "placed"
    return plan, stage_times(progress.marks, t0, t1), t1 - t0


def test_two_speed_steps_are_one_stage_each_and_the_stages_add_up():
    slow = dict(approach_slow_m=0.03, lift_slow_m=0.02, setdown_slow_m=0.03, retreat_slow_m=0.02)
    plan, stages, total = _stages(_cell(**slow))
    _, one_speed, one_total = _stages(_cell())
    assert list(stages) == list(one_speed) == ["waypoint", "pre-grasp", "grasp", "lift", "transfer", "place",
                                               "retreat", "home"]
    assert sum(stages.values()) == pytest.approx(total, abs=0.01)
    for name in ("grasp", "lift", "place", "retreat"):
        prev = plan.steps[plan.names.index(name) - 1]
        start, expected = prev.pose, 0.0
        for pose, speed in step_moves(prev.pose, plan.step(name)):     # each sub-move from a stop to a stop
            expected += trapezoid_duration(float(np.linalg.norm(pose.position_m - start.position_m)), speed, 1.0)
            start = pose
        assert stages[name] == pytest.approx(expected, abs=0.01)
        assert stages[name] < one_speed[name]
    for name in ("waypoint", "pre-grasp", "transfer", "home"):
        assert stages[name] == pytest.approx(one_speed[name], abs=1e-3)
    assert total < one_total
