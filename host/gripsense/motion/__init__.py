"""Motion planning: the pick sequence checked before anything moves, its execution, the vacuum approach."""

from gripsense.motion.execute import ExecutionReport, execute_plan
from gripsense.motion.planner import PickPlan, PlanError, PlanStep, plan_pick
from gripsense.motion.vacuum import VacuumApproachResult, vacuum_approach

__all__ = ["ExecutionReport", "PickPlan", "PlanError", "PlanStep", "VacuumApproachResult", "execute_plan",
           "plan_pick", "vacuum_approach"]
