"""Pick planning: the paper's sequence of named poses, every pose and segment checked before anything moves.

initial -> waypoint -> pre-grasp -> grasp -> lift -> transfer -> place -> retreat -> initial.
Straight-line segments (orientation slerped) except the first and last, which are joint moves
from and to the initial joints. A straight step may have two speeds (`PlanStep.fast_speed_m_s`):
slowly only over the part of it near a contact (the last cm of the jaws' approach and of the
set-down, the first of the lift and of the retreat), at [arm] speed the rest; `step_moves` cuts it. Each pose passes the workspace box and table clearances
(gripsense.arm.safety), IK within the joint limits (seeded from the previous pose so the arm
keeps one configuration), and every segment is checked at `segment_step_m` along its length.
A plan that fails raises PlanError naming the pose and the reason.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from gripsense.arm import kinematics
from gripsense.arm.errors import UnsafeMotionError
from gripsense.arm.pose import Pose
from gripsense.arm.safety import pose_violation
from gripsense.config.cell import CellConfig

# A joint moving more than this between two checks of a straight segment means the line
# crosses a singularity or a configuration change; the controller would refuse or flail.
MAX_JOINT_STEP_RAD = np.radians(20.0)
# Joint moves (first and last segment) are checked at this joint spacing.
JOINT_CHECK_STEP_RAD = np.radians(2.0)
# Straight segments are checked at least this often in orientation change.
ROTATION_CHECK_STEP_RAD = np.radians(3.0)
# After the release the jaws back off until their tips clear the placed object's top by this much
# before the joint move home, which sweeps the tool sideways: an 85 mm retreat from a grasp 90 mm
# below a bottle's cap left the fingers around its neck, and the move home knocked it over
# (measured on the MuJoCo world). The tips stand half a pad plus 3 mm below the TCP (world.gripper).
RETREAT_TOP_CLEARANCE_M = 0.02
FINGER_TIP_BELOW_TCP_M = 0.025


class PlanError(UnsafeMotionError):
    """The plan is unsafe or unreachable; `pose` names the offending step."""

    def __init__(self, message: str, pose: str):
        super().__init__(message)
        self.pose = pose


SLOW_AT = ("start", "end")


@dataclass(frozen=True)
class PlanStep:
    """Go to `pose` (TCP, base frame) by `motion`: "joint" (joint-interpolated to `joints_rad`),
    "linear" (straight line), or "until_seal" (straight line at the vacuum approach speed,
    stopping as soon as the seal is seen; `pose` is then the deepest allowed point).

    A two-speed linear step (`fast_speed_m_s` set) goes at `speed_m_s` only over `slow_m` of its
    line at its `slow_at` end ("end": the last `slow_m` before `pose`; "start": the first after the
    previous pose) and at `fast_speed_m_s` over the rest (`step_moves`); `slow_m` 0 is all fast.
    Without `fast_speed_m_s` the whole step goes at `speed_m_s`."""

    name: str
    pose: Pose
    joints_rad: np.ndarray
    motion: str
    speed_m_s: float
    fast_speed_m_s: float | None = None
    slow_m: float | None = None
    slow_at: str | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "motion": self.motion, "speed_m_s": self.speed_m_s,
                "fast_speed_m_s": self.fast_speed_m_s, "slow_m": self.slow_m, "slow_at": self.slow_at,
                "joints_deg": [round(float(v), 4) for v in np.degrees(self.joints_rad)], **self.pose.to_dict()}


@dataclass(frozen=True)
class PickPlan:
    tool: str
    steps: list[PlanStep]
    grasp: Pose
    checked_poses: int = 0
    notes: list[str] = field(default_factory=list)

    def step(self, name: str) -> PlanStep:
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.steps]

    def to_dict(self) -> dict:
        return {"tool": self.tool, "checked_poses": self.checked_poses, "grasp": self.grasp.to_dict(),
                "steps": [s.to_dict() for s in self.steps], "notes": self.notes}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)


def _ik(pose: Pose, tcp: Pose, seed, name: str) -> np.ndarray:
    try:
        return kinematics.inverse_kinematics(pose, tcp, seed_rad=seed).joints_rad
    except kinematics.UnreachableError as exc:
        raise PlanError(f"pick plan: pose {name!r} cannot be reached: {exc}", name) from None


def _check_pose(name: str, pose: Pose, tcp: Pose, cell: CellConfig, where: str = "") -> None:
    why = pose_violation(pose, pose @ tcp.inverse(), cell.workspace)
    if why:
        raise PlanError(f"pick plan: pose {name!r}{where} {pose!r} is unsafe: {why}; "
                        "move the object inside the pick area or adjust [workspace]/[motion] in the cell file", name)


def line_pose(start: Pose, end: Pose, s: float) -> Pose:
    """The pose a fraction `s` of the way along the straight segment from `start` to `end`
    (position interpolated, orientation slerped): the line `_check_line` checks."""
    slerp = Slerp([0.0, 1.0], Rotation.concatenate([start.rotation, end.rotation]))
    return Pose(start.position_m + s * (end.position_m - start.position_m), slerp([s])[0])


def step_moves(start: Pose, step: PlanStep) -> list[tuple[Pose, float]]:
    """The straight moves (target, speed) that make linear step `step` from `start` (the pose the
    previous step ends at). A two-speed step is cut at a pose on its own line, `slow_m` from its
    slow end: every sub-move lies on the segment `_check_line` checked for the step, so the plan's
    checks (workspace, IK, no reconfiguration) cover them as they cover the whole step."""
    if step.fast_speed_m_s is None:
        return [(step.pose, step.speed_m_s)]
    length = float(np.linalg.norm(step.pose.position_m - start.position_m))
    if step.slow_m <= 0.0 or length <= 0.0:
        return [(step.pose, step.fast_speed_m_s)]
    if step.slow_m >= length:
        return [(step.pose, step.speed_m_s)]
    if step.slow_at == "start":
        return [(line_pose(start, step.pose, step.slow_m / length), step.speed_m_s), (step.pose, step.fast_speed_m_s)]
    return [(line_pose(start, step.pose, 1.0 - step.slow_m / length), step.fast_speed_m_s), (step.pose, step.speed_m_s)]


def _two_speed(step: PlanStep, start: Pose, slow_m: float, slow_at: str, fast_speed_m_s: float) -> PlanStep:
    """`step` (from `start`) slow only over `slow_m` at its `slow_at` end, at `fast_speed_m_s` the rest;
    unchanged where the slow part covers the whole line or the fast speed is no faster (the example
    cell's `inf`: its plan stays one speed per step)."""
    length = float(np.linalg.norm(step.pose.position_m - start.position_m))
    if slow_m >= length or fast_speed_m_s <= step.speed_m_s:
        return step
    return replace(step, fast_speed_m_s=fast_speed_m_s, slow_m=float(slow_m), slow_at=slow_at)


def _check_line(name: str, start: Pose, end: Pose, q_start: np.ndarray, tcp: Pose, cell: CellConfig) -> tuple[np.ndarray, int]:
    """Follow the straight segment to pose `name`; returns the joints at its end and the checks made."""
    length, angle = start.distance_to(end)
    steps = max(1, int(np.ceil(max(length / cell.motion.segment_step_m, angle / ROTATION_CHECK_STEP_RAD))))
    q = q_start
    for i, s in enumerate(np.linspace(0.0, 1.0, steps + 1)[1:], start=1):
        p = line_pose(start, end, s)
        _check_pose(name, p, tcp, cell, where=f" (segment, {s:.0%} of the way)")
        q_next = _ik(p, tcp, q, name)
        if np.max(np.abs(q_next - q)) > MAX_JOINT_STEP_RAD:
            raise PlanError(f"pick plan: the straight segment to {name!r} crosses a singularity at {s:.0%} of the way "
                            f"({p!r}); the arm would have to reconfigure; change the grasp orientation", name)
        q = q_next
    return q, steps


def _check_joint_move(name: str, q_from: np.ndarray, q_to: np.ndarray, tcp: Pose, cell: CellConfig) -> int:
    steps = max(1, int(np.ceil(np.max(np.abs(q_to - q_from)) / JOINT_CHECK_STEP_RAD)))
    for s in np.linspace(0.0, 1.0, steps + 1):
        flange = kinematics.forward_kinematics(q_from + s * (q_to - q_from))
        why = pose_violation(flange @ tcp, flange, cell.workspace)
        if why:
            raise PlanError(f"pick plan: the joint move to {name!r} is unsafe at {s:.0%} of the way: {why}", name)
    return steps + 1


def plan_pick(grasp: Pose, tool: str, cell: CellConfig, place_position_m=None,
              object_base_z_m: float = 0.0, start_joints_rad=None, use_symmetry: bool = True,
              object_top_z_m: float | None = None, place_turn_deg: float = 0.0,
              lift_to_carry: bool = False) -> PickPlan:
    """Plan a pick of an object grasped at `grasp` (TCP pose of `tool`, base frame) and its placing.

    With `use_symmetry`, a grasp that cannot be planned is retried turned about its approach
    axis where the tool does not care: 180° for the parallel jaw (symmetric), 90°, 180° and
    270° for the round suction cup; the plan's notes say so. The first error is raised if
    no variant works. The rest of this docstring describes one variant (`plan_pick_exact`).
    """
    turns = [0.0] if not use_symmetry else ([0.0, 90.0, 180.0, 270.0] if tool == "vacuum" else [0.0, 180.0])
    first_error = None
    # the waypoint is lowered (`_reachable_waypoint`) only where no turn reaches it at the cell's height
    for lower in (False, True):
        at_waypoint = False
        for turn in turns:
            variant = grasp if turn == 0.0 else Pose(grasp.position_m, grasp.rotation * Rotation.from_euler("z", turn, degrees=True))
            try:
                plan = plan_pick_exact(variant, tool, cell, place_position_m, object_base_z_m, start_joints_rad,
                                       object_top_z_m, place_turn_deg, lower_waypoint=lower,
                                       lift_to_carry=lift_to_carry)
            except PlanError as exc:
                first_error = first_error or exc
                at_waypoint |= exc.pose == "waypoint"
                if exc.pose == "grasp" and ("pick area" in str(exc) or "not downwards" in str(exc)):
                    raise first_error  # the same for every turn about the approach axis
                continue
            if turn:
                plan.notes.append(f"the grasp as given could not be planned ({first_error}); "
                                  f"planned turned {turn:.0f} deg about the approach axis, which the {tool} tool allows")
            return plan
        if not at_waypoint:
            break
    raise first_error


def _retreat_line(place_pose: Pose, length_m: float, place_step, tcp, cell) -> tuple[Pose, np.ndarray, int]:
    """(pose, joints at its end, checks made) of a retreat `length_m` back from the place, checked."""
    pose = place_pose.translated(-place_pose.axis(2) * length_m)
    _check_pose("retreat", pose, tcp, cell)
    return (pose, *_check_line("retreat", place_step.pose, pose, place_step.joints_rad, tcp, cell))


def _reachable_retreat(place_pose: Pose, retreat_m: float, place_step, tcp, cell,
                       notes: list[str]) -> tuple[Pose, np.ndarray, int]:
    """The longest retreat, from `retreat_m` down to the cell's in 1 cm steps, that the arm
    reaches along a checked line from the place, as `_retreat_line` gives it: a tall object
    under a place near the edge of the reach keeps part of the clearance rather than the plan
    failing. The cell's own retreat is checked last, and its refusal is the plan's."""
    m = cell.motion
    lengths = [float(v) for v in np.arange(retreat_m, m.retreat_offset_m, -0.01)]
    for length in lengths + [m.retreat_offset_m]:
        try:
            checked = _retreat_line(place_pose, length, place_step, tcp, cell)
        except PlanError:
            if length == m.retreat_offset_m:
                raise
            continue
        if length < retreat_m - 1e-9:
            notes.append(f"retreat shortened to {length * 1000:.0f} mm (the arm does not reach "
                         f"{retreat_m * 1000:.0f} mm above this place): the fingers may not clear the object's top")
        return checked


WAYPOINT_STEP_M = 0.02


def _reachable_waypoint(waypoint: Pose, pregrasp: Pose, tcp: Pose, cell: CellConfig, notes: list[str]) -> Pose:
    """The waypoint at the cell's height, or lowered in WAYPOINT_STEP_M steps towards the pre-grasp
    (no lower) where the arm does not reach it: a cup grasp tilted 21 deg at the clearing pick area's
    far edge put the flange out of reach 26 cm up and was never tried (bench scene 2's box), though
    the pre-grasp below it was reachable. A lowered waypoint goes one step below the first height
    the arm reaches: at that height the world's arm, with the bench's TCP and calibration errors,
    found the line's end out of reach. Unchanged where nothing lower is reached either (the plan
    then refuses the waypoint, as before)."""
    top, low = float(waypoint.position_m[2]), float(pregrasp.position_m[2])
    heights = [float(z) for z in np.arange(top, low, -WAYPOINT_STEP_M)] + [low]

    def at(z):
        return Pose(np.array([waypoint.position_m[0], waypoint.position_m[1], z]), waypoint.rotation)

    def reached(z) -> bool:
        try:
            kinematics.inverse_kinematics(at(z), tcp, seed_rad=np.radians(cell.arm.initial_joints_deg))
        except kinematics.UnreachableError:
            return False
        return True

    first = next((i for i, z in enumerate(heights) if reached(z)), None)
    if first is None or first == 0:
        return waypoint
    if first + 1 < len(heights) and reached(heights[first + 1]):
        first += 1
    z = heights[first]
    notes.append(f"waypoint lowered to {z * 1000:.0f} mm (the arm does not reach {top * 1000:.0f} mm above this grasp)")
    return at(z)


def plan_pick_exact(grasp: Pose, tool: str, cell: CellConfig, place_position_m=None,
                    object_base_z_m: float = 0.0, start_joints_rad=None,
                    object_top_z_m: float | None = None, place_turn_deg: float = 0.0,
                    lower_waypoint: bool = False, lift_to_carry: bool = False) -> PickPlan:
    """Plan a pick of an object grasped exactly at `grasp` (TCP pose of `tool`, base frame).

    `grasp`: for the parallel jaw the TCP between the fingertips at the grasp; for the vacuum
    cup the estimated contact point on the surface with the cup's axis (tool z) along the
    approach. `place_position_m` (default: [place] of the cell) is where the object's base
    goes; `object_base_z_m` is the height of the object's base now (the table: 0), so the
    object is set down at the same height above its base. The tool keeps the grasp
    orientation from the waypoint to the lift; `place_turn_deg` turns it (and the object) about
    the vertical through the TCP during the transfer (the clearing loop fits a long object into
    the place area so; 0: carried without turning) and keeps that to the retreat. `object_top_z_m` (the object's top as seen,
    base frame): the jaws' retreat is long enough for their tips to clear it by
    RETREAT_TOP_CLEARANCE_M. `lower_waypoint`: a waypoint the arm does not reach at the cell's
    height is lowered towards the pre-grasp (`_reachable_waypoint`). `lift_to_carry` (clearing):
    the lift rises straight to the carry height (where the arm can), not by lift_height_m only.
    Raises PlanError naming the failing pose.
    """
    tool_cfg = cell.tool(tool)
    tcp = tool_cfg.tcp_pose()
    m = cell.motion
    notes: list[str] = []

    if not cell.pick_area.contains(grasp.position_m[:2].tolist() + [0.0]):
        why = cell.pick_area.violation(grasp.position_m[:2].tolist() + [0.0])
        raise PlanError(f"pick plan: pose 'grasp' {grasp!r} is outside the pick area ({why}); "
                        "place the object inside [pick_area] of the cell file", "grasp")
    approach = grasp.axis(2)  # the tool's z axis: from the flange towards the object
    if approach[2] > -0.2:
        raise PlanError(f"pick plan: pose 'grasp' approaches along {np.round(approach, 3).tolist()}, which is not "
                        "downwards (tool z must point at least 11.5 deg below the horizontal); the arm would "
                        "sweep the table", "grasp")

    place_xyz = np.asarray(cell.place.position_m if place_position_m is None else place_position_m, dtype=float)
    grasp_height = grasp.position_m[2] - object_base_z_m  # TCP height above the object's base
    # turned in the base frame (about the vertical), so the object keeps how it rests, only its heading changes
    place_rotation = (Rotation.from_euler("z", place_turn_deg, degrees=True) * grasp.rotation if place_turn_deg
                      else grasp.rotation)
    place_pose = Pose(place_xyz + [0.0, 0.0, grasp_height + cell.place.release_clearance_m], place_rotation)

    pregrasp = grasp.translated(-approach * m.pregrasp_offset_m)
    waypoint = Pose(np.array([pregrasp.position_m[0], pregrasp.position_m[1],
                              max(m.waypoint_height_m, pregrasp.position_m[2])]), grasp.rotation)
    if lower_waypoint:
        waypoint = _reachable_waypoint(waypoint, pregrasp, tcp, cell, notes)
    plain_lift = grasp.translated([0.0, 0.0, m.lift_height_m])
    carry_z = max(m.transfer_height_m, plain_lift.position_m[2], place_pose.position_m[2] + m.lift_height_m)
    transfer = Pose(np.array([place_pose.position_m[0], place_pose.position_m[1], carry_z]), place_rotation)
    # `lift_to_carry` (clearing): the lift goes straight up to the carry height, so the carry
    # crosses the table level. A transfer rising on the diagonal from a lift of lift_height_m was
    # still low over the pick area: a bottle hanging 11 cm under the TCP swept a block standing
    # 10 cm away off the table (clearing bench seed 1 scene 2), though the carry height cleared it
    # by 3 cm. A lone object (`pick`) has nothing beside it: its lift stays the paper's.
    lift = (plain_lift if not lift_to_carry or carry_z <= plain_lift.position_m[2] + 1e-9
            else grasp.translated([0.0, 0.0, carry_z - float(grasp.position_m[2])]))
    retreat_m = m.retreat_offset_m
    if tool == "parallel" and object_top_z_m is not None:
        # the top above the TCP at the place, reached along the approach's vertical component
        top_above_tcp = object_top_z_m - grasp.position_m[2]
        rise = top_above_tcp + FINGER_TIP_BELOW_TCP_M + RETREAT_TOP_CLEARANCE_M
        retreat_m = max(retreat_m, rise / max(-approach[2], 0.2))
        if retreat_m > m.retreat_offset_m:
            notes.append(f"retreat {retreat_m * 1000:.0f} mm (not {m.retreat_offset_m * 1000:.0f}): the fingers "
                         f"clear the object's top by {RETREAT_TOP_CLEARANCE_M * 1000:.0f} mm before the move home")
    retreat = place_pose.translated(-place_pose.axis(2) * retreat_m)
    if tool == "vacuum":
        # Descend past the estimated surface by at most max_extra_depth_m, never below the table clearance.
        depth = min(cell.vacuum.max_extra_depth_m,
                    max(0.0, (grasp.position_m[2] - cell.workspace.table_clearance_m) / -approach[2]))
        grasp_step = ("grasp", grasp.translated(approach * depth), "until_seal", cell.vacuum.approach_speed_m_s)
        notes.append(f"vacuum: the approach slows {cell.vacuum.approach_start_m * 1000:.0f} mm before the estimated "
                     f"surface and stops at the seal, at most {depth * 1000:.1f} mm past it; "
                     "'lift' is then taken from where it stopped")
    else:
        grasp_step = ("grasp", grasp, "linear", m.slow_speed_m_s)

    initial_q = np.radians(cell.arm.initial_joints_deg) if start_joints_rad is None else np.asarray(start_joints_rad, float)
    bad = kinematics.joint_limit_violations(initial_q)
    if bad:
        raise PlanError(f"pick plan: pose 'initial' has joints out of limits: {'; '.join(bad)}", "initial")
    initial = kinematics.forward_kinematics(initial_q, tcp)
    _check_pose("initial", initial, tcp, cell)

    sequence = [("waypoint", waypoint, "linear", cell.arm.speed_m_s),
                ("pre-grasp", pregrasp, "linear", cell.arm.speed_m_s),
                grasp_step,
                ("lift", lift, "linear", m.slow_speed_m_s),
                ("transfer", transfer, "linear", cell.arm.speed_m_s),
                ("place", place_pose, "linear", m.slow_speed_m_s),
                ("retreat", retreat, "linear", m.slow_speed_m_s)]
    # Which end of a slow step is near the contact, and how much of it stays slow ([motion] *_slow_m):
    # the fingers meet the object at the grasp's end, it leaves the table at the lift's start, meets
    # the table at the set-down's end, and the open pads leave it at the retreat's start.
    # The set-down's slow part also covers the support height the object is set down as if lifted
    # from (`object_base_z_m`): were that estimate wrong, the object would meet the table up to that
    # much before the set-down's end, and it must meet it slowly. A block beside a taller bottle,
    # its support read 8.2 cm off the bottle's side, met the table at arm speed (1810 N on the cup).
    slow_parts = {"grasp": (m.approach_slow_m, "end"), "lift": (m.lift_slow_m, "start"),
                  "place": (m.setdown_slow_m + max(0.0, object_base_z_m), "end"), "retreat": (m.retreat_slow_m, "start")}
    steps = [PlanStep("initial", initial, initial_q, "joint", 0.0)]
    checked = 1
    for name, pose, motion, speed in sequence:
        if name == "retreat" and retreat_m > m.retreat_offset_m:
            pose, q, n = _reachable_retreat(place_pose, retreat_m, steps[-1], tcp, cell, notes)
        else:
            try:
                _check_pose(name, pose, tcp, cell)
                q, n = _check_line(name, steps[-1].pose, pose, steps[-1].joints_rad, tcp, cell)
            except PlanError as exc:
                if name != "lift" or pose is plain_lift:
                    raise
                # the arm does not rise straight to the carry height here: the plain lift, the carry
                # rising from it on the diagonal (as before the rule above)
                notes.append(f"lift {m.lift_height_m * 1000:.0f} mm only, the carry rising from there on the "
                             f"diagonal: the lift to the carry height is refused ({exc})")
                pose = plain_lift
                _check_pose(name, pose, tcp, cell)
                q, n = _check_line(name, steps[-1].pose, pose, steps[-1].joints_rad, tcp, cell)
        checked += n
        step = PlanStep(name, pose, q, motion, speed)
        if motion == "linear" and name in slow_parts:
            step = _two_speed(step, steps[-1].pose, *slow_parts[name], cell.arm.speed_m_s)
        steps.append(step)
        if name == "grasp" and motion == "until_seal":
            # The lift may start anywhere between the surface and the deepest point: check from the surface too.
            _check_pose("lift", grasp, tcp, cell)
    checked += _check_joint_move("initial", steps[-1].joints_rad, initial_q, tcp, cell)
    steps.append(PlanStep("initial", initial, initial_q, "joint", 0.0))
    return PickPlan(tool=tool, steps=steps, grasp=grasp, checked_poses=checked, notes=notes)
