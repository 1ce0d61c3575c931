"""Run a checked PickPlan on an Arm, calling the gripper at the grasp and the release.

The gripper is passed in as callables so that the same code drives the firmware link, the
emulator, or a test double: `grasp()` closes the parallel jaw until contact (returns False if
nothing was gripped), `release()` opens it; for the vacuum tool the pump is the arm's and the
seal comes from `seal_seen()`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from gripsense.arm.interface import Arm
from gripsense.arm.pose import Pose
from gripsense.motion.planner import PickPlan, PlanError, PlanStep, _check_joint_move, _check_line, step_moves
from gripsense.motion.vacuum import VacuumApproachResult, vacuum_approach


@dataclass
class ExecutionReport:
    outcome: str = "not started"     # "placed", "no grasp", "no seal"
    reached: list[tuple[str, float, Pose]] = field(default_factory=list)   # (step, arm time s, TCP pose)
    vacuum: VacuumApproachResult | None = None

    def to_dict(self) -> dict:
        return {"outcome": self.outcome,
                "reached": [{"step": n, "t_s": t, **p.to_dict()} for n, t, p in self.reached],
                "vacuum": self.vacuum.to_dict() if self.vacuum else None}


def execute_plan(arm: Arm, plan: PickPlan, cell, grasp: Callable[[], bool] | None = None,
                 release: Callable[[], None] | None = None, seal_seen: Callable[[], bool] | None = None,
                 progress: Callable[[str], None] | None = None,
                 before_step: Callable[[PlanStep], None] | None = None,
                 after_step: Callable[[PlanStep], None] | None = None) -> ExecutionReport:
    """Execute `plan` step by step. Without a grip (or seal) the arm backs off to the pre-grasp
    and returns to the initial pose, and the report says why.

    `before_step(step)` runs just before each step's motion (the pick uses it to tell the gripper
    board that the lift begins) and `after_step(step)` once the step's pose is reached."""
    report = ExecutionReport()
    arm.select_tool(plan.tool)
    say = progress or (lambda _msg: None)

    def reached(name):
        report.reached.append((name, arm.time_s(), arm.get_pose()))
        say(f"{name}: reached")

    steps = list(plan.steps)
    line_start = steps[0].pose     # where the current straight step starts: the plan's previous pose
    i = 0
    while i < len(steps):
        step = steps[i]
        if before_step is not None:
            before_step(step)
        if step.motion == "joint":
            arm.move_joints(step.joints_rad)
        elif step.motion == "until_seal":
            if seal_seen is None:
                raise PlanError("pick plan: the vacuum approach needs seal_seen (the firmware's seal event)", step.name)
            # Fast to where the slow descent starts (if the pre-grasp is further out), then slowly.
            approach = plan.grasp.axis(2)
            slow_start = plan.grasp.translated(-approach * cell.vacuum.approach_start_m)
            if (slow_start.position_m - arm.get_pose().position_m) @ approach > 0:
                arm.move_linear(slow_start, steps[i - 1].speed_m_s)
            report.vacuum = vacuum_approach(arm, step.pose, seal_seen, cell.vacuum)
            if not report.vacuum.sealed:
                arm.set_vacuum(False)
                report.outcome = "no seal"
                _back_out(arm, plan, reached)
                return report
            # Lift from where the cup actually stopped, re-checked because it is a new pose.
            lift = steps[i + 1]
            stop = report.vacuum.stop_pose
            new_lift = stop.translated(lift.pose.position_m - plan.grasp.position_m)
            q_lift, _ = _check_line(lift.name, stop, new_lift, arm.get_joints(), arm.tool.tcp_pose(), cell)
            steps[i + 1] = replace(lift, pose=new_lift)
            line_start = stop
            steps[i + 2:] = _set_down_from_seal(steps[i + 2:], new_lift, q_lift,
                                                float(stop.position_m[2] - plan.grasp.position_m[2]), arm, cell, say)
        else:
            # a two-speed step's sub-moves, each on the line the plan checked from line_start
            for pose, speed in step_moves(line_start, step):
                arm.move_linear(pose, speed)
        if step.motion != "until_seal":
            line_start = step.pose
        if after_step is not None:
            after_step(step)
        reached(step.name)
        if step.name == "grasp" and plan.tool != "vacuum":
            if grasp is not None and not grasp():
                report.outcome = "no grasp"
                if release is not None:
                    release()
                _back_out(arm, plan, reached)
                return report
        if step.name == "place":
            if plan.tool == "vacuum":
                arm.set_vacuum(False)
            elif release is not None:
                release()
        i += 1
    report.outcome = "placed"
    return report


REBASE_MIN_M = 0.0005        # a seal this close to the planned grasp height leaves the plan as it is
REBASED_STEPS = ("transfer", "place", "retreat")


def _set_down_from_seal(rest: list[PlanStep], lift: Pose, q_lift: np.ndarray, dz_m: float, arm: Arm, cell,
                        say) -> list[PlanStep]:
    """The steps after the lift, the carry and the set-down moved up by `dz_m`, how far above the
    planned grasp the cup sealed (below it: down). The object hangs from where the cup met it, and the
    plan set it down from the grasp the cloud gave, whose height the realistic bench's hand-eye and
    depth-scale errors move by up to 5 mm; the cup goes past it until it seals. The set-down was off
    by as much: on seeds 0 and 1's clearing tables the seals lay -4.7 to +5.6 mm from the planned
    grasp, and with the 5 mm release clearance a seal over 5 mm up presses the object into the table,
    one below drops it from that much higher. Each moved line (and the joint move home) is checked
    as the planner checks it; if one fails, the plan's own steps are kept, as planned and checked."""
    if abs(dz_m) < REBASE_MIN_M:
        return rest
    tcp = arm.tool.tcp_pose()
    moved, start, q = [], lift, q_lift
    try:
        for step in rest:
            if step.name in REBASED_STEPS and step.motion == "linear":
                pose = step.pose.translated([0.0, 0.0, dz_m])
                q, _ = _check_line(step.name, start, pose, q, tcp, cell)
                step, start = replace(step, pose=pose, joints_rad=q), pose
            elif step.motion == "joint":
                _check_joint_move(step.name, q, np.asarray(step.joints_rad, float), tcp, cell)
                q = np.asarray(step.joints_rad, float)
            moved.append(step)
    except PlanError as exc:
        say(f"vacuum: sealed {dz_m * 1000:+.1f} mm from the planned grasp; set down as planned ({exc})")
        return rest
    say(f"vacuum: sealed {dz_m * 1000:+.1f} mm from the planned grasp; the carry and set-down move with it")
    return moved


def _back_out(arm: Arm, plan: PickPlan, reached) -> None:
    pre = plan.step("pre-grasp")
    arm.move_linear(pre.pose, pre.speed_m_s)
    reached("pre-grasp")
    arm.move_joints(plan.steps[0].joints_rad)
    reached("initial")


def plan_duration_estimate_s(plan: PickPlan, accel_m_s2: float) -> float:
    """Lower bound of the motion time of the straight segments (for progress displays), each
    two-speed step as its sub-moves."""
    from gripsense.arm.profile import trapezoid_duration
    total = 0.0
    for a, b in zip(plan.steps, plan.steps[1:]):
        if b.motion == "joint":
            continue
        start = a.pose
        for pose, speed in step_moves(a.pose, b):
            total += trapezoid_duration(float(np.linalg.norm(pose.position_m - start.position_m)), speed, accel_m_s2)
            start = pose
    return total
