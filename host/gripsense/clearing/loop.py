"""The clearing loop (`gripsense clear --sim`): capture, segment every object, choose, pick, place packed, capture again, until the table is empty or K attempts are spent.

Each attempt is one pick as `pipeline.pick` carries it out (`_go_initial`, `_execute`: plan,
grip session, compensation, the world's verdict), on one `ClearingRig` kept for the run, so
the arm's simulated time runs on over the attempts. An attempt succeeds when the pick does
(placed, nothing dropped or crushed, within the slot) and the object ends on the table, not on
another. The run folder (`write_clear_run`) has attempt-NN/ as `pick` writes, summary.csv,
before.png, after.png, attempts.png and report.json (the `--json` object).
"""

from __future__ import annotations

import csv
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from gripsense.clearing import choose as ch
from gripsense.clearing.place import (PlaceArea, fingers_outline, outline, seen_above_table, support_height_m,
                                      support_ring, turned_about, turned_grasp)
from gripsense.clearing.rig import ClearingRig, grasp_area
from gripsense.clearing.scene import ClutterScene
from gripsense.clearing.timing import TimedProgress, stage_times
from gripsense.errors import GripsenseError, HardwareError, InputError
from gripsense.pipeline.gripper import jaw_opening_m, servo_model
from gripsense.pipeline.pick import PickOptions, _execute, _go_initial, object_top_z_m
from gripsense.pipeline.result import PickResult
from gripsense.pipeline.stages import Progress

DEFAULT_MAX_ATTEMPTS_PER_OBJECT = 2
MAX_UNPLANNED = 20           # grasps in a row the planner refuses before the run gives up


@dataclass
class ClearOptions:
    seed: int = 0
    max_attempts: int | None = None       # None: twice the objects
    mode: str = "both"                    # both tools, or the ablations "jaw" / "cup"
    compensation: bool = True
    firmware: str = "emulator"
    profile: str = "realistic"
    cell: str | None = None
    run_dir: str | None = None
    quiet: bool = False


@dataclass
class Attempt:
    index: int
    object: str
    object_id: int
    tool: str
    success: bool
    failure_reason: str | None
    t_start_s: float
    t_end_s: float
    dropped: bool = False
    crushed: bool = False
    unplanned: bool = False                 # the planner found no motion: nothing moved
    hardware_fault: bool = False            # the board reset or faulted: the run ends here
    stages_s: dict = field(default_factory=dict)   # arm time per stage (clearing.timing.stage_times)


@dataclass
class ClearResult:
    objects: int
    cleared: int = 0
    attempts: int = 0
    successes: int = 0
    picks_per_hour: float = 0.0
    arm_time_s: float = 0.0
    crushed: int = 0
    dropped_outside: int = 0
    final: list[dict] = field(default_factory=list)     # per object: id, name, where it ends (place, pick, elsewhere)
    stopped_because: str = ""
    mode: str = "both"
    compensation: bool = True
    seed: int | None = None
    simulated: bool = True                  # the MuJoCo world (arm time simulated), or the bench (wall time)
    attempt_list: list[Attempt] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["attempts_list"] = d.pop("attempt_list")
        d["attempts"] = self.attempts
        return d


def check_options(opts: ClearOptions) -> None:
    if opts.mode not in ch.MODES:
        raise InputError(f"tool mode {opts.mode!r}: use one of {', '.join(ch.MODES)}")
    if opts.max_attempts is not None and opts.max_attempts < 1:
        raise InputError(f"--max-attempts {opts.max_attempts}: give 1 or more")
    if opts.seed < 0:
        raise InputError(f"--seed {opts.seed}: use a non-negative integer")


@dataclass
class _State:
    """What the loop remembers between attempts."""

    area: PlaceArea
    failures: list = field(default_factory=list)     # (middle_xy, tool, turn_deg, moved, look) of each failure
    no_room: list = field(default_factory=list)      # middles of objects no place area has room for, since the last attempt
    pictures: dict = field(default_factory=dict)
    unplanned: int = 0
    crushed: set = field(default_factory=set)        # scene ids of crushed objects: left where they are, never tried again


def run_clear(scene: ClutterScene | None, opts: ClearOptions, on_attempt=None) -> ClearResult:
    """Clear `scene` in the MuJoCo world, or with scene None the bench's table (the cell's arm,
    camera and board, `bench_rig`); the result says what was cleared, how, and how fast.

    `on_attempt(attempt)` is called as each attempt ends. Ctrl-C stops the arm, writes the run
    folder with the attempts that finished, and is raised again."""
    from gripsense.config.cell import load_cell
    check_options(opts)
    cell = load_cell(opts.cell)
    say = Progress(opts.quiet)
    sim = scene is not None
    result = ClearResult(objects=len(scene.objects) if sim else 0, mode=opts.mode, compensation=opts.compensation,
                         seed=scene.seed if sim else None, simulated=sim)
    run_dir = Path(opts.run_dir) if opts.run_dir else None
    state = _State(PlaceArea(cell))
    interrupted = None
    with ExitStack() as stack:
        if sim:
            rig = ClearingRig(cell, scene, stack, firmware=opts.firmware, seed=opts.seed, profile=opts.profile)
        else:
            from gripsense.clearing.bench_rig import BenchClearingRig
            rig = BenchClearingRig(cell, stack)
        t0 = rig.clock.now()
        try:
            _clear_steps(rig, cell, opts, result, state, run_dir, say, on_attempt)
        except KeyboardInterrupt as exc:
            result.stopped_because = "interrupted by the user (Ctrl-C)"
            interrupted = exc
            try:
                rig.arm.stop()
            except GripsenseError as stop_error:
                say(f"could not stop the arm: {stop_error}")
        result.arm_time_s = rig.clock.now() - t0
        rig.read_poses()
        (_tally if sim else _tally_bench)(result, rig, state.area, cell)
    result.picks_per_hour = 3600.0 * result.successes / result.arm_time_s if result.arm_time_s > 0 else 0.0
    if run_dir is not None:
        write_clear_run(run_dir, result, state.pictures, say)
    if interrupted is not None:
        raise interrupted
    return result


def _clear_steps(rig, cell, opts: ClearOptions, result: ClearResult, state: _State, run_dir, say, on_attempt) -> None:
    """Capture, choose, pick, until the pick area is empty, nothing can be tried, or K attempts are spent."""
    popts = PickOptions(sim=rig.simulated, seed=opts.seed, firmware=opts.firmware, compensation=opts.compensation,
                        quiet=True, profile=opts.profile)
    narrow = servo_model(cell, rig.simulated) is not None     # a bad calibration file stops the run before anything moves
    while True:
        # captured after the last attempt too: the bench counts what is left from it, and `after` shows it
        frame, T, owner = _capture(rig, popts, say)
        state.pictures.setdefault("before", frame.color_rgb)
        state.pictures["after"] = frame.color_rgb
        cands = _not_crushed(ch.candidates(frame, T, cell), owner, rig, state, say)
        ids = None if rig.simulated else _track(rig, cands, result)
        limit = opts.max_attempts or DEFAULT_MAX_ATTEMPTS_PER_OBJECT * result.objects
        if result.attempts >= limit:
            result.stopped_because = f"{limit} attempts spent"
            return
        if not cands:
            result.stopped_because = ("only crushed objects are left" if state.crushed else "the pick area is empty")
            return
        choice = ch.choose(frame, T, cands, state.failures, opts.mode, cell.gripper.jaw(), grasp_area(cell),
                           state.no_room, narrow)
        for line in (choice.skipped if choice is not None else ch.LAST_SKIPPED):
            say(f"passed over: {line}")
        if choice is None:
            result.stopped_because = f"none of the {len(cands)} objects left can be tried ({opts.mode})"
            return
        k = (_which(owner, choice.candidate.mask, rig, (frame, T, choice.perception.grasp)) if ids is None
             else ids[cands.index(choice.candidate)])
        gap = jaw_gap_m(choice, cell) if narrow else None
        base_z = support_height_m(support_ring(frame, choice.candidate.mask, T), choice.perception.cloud)
        others = [c for c in cands if c is not choice.candidate]
        carry_z = carry_height_m(choice, others, base_z, cell)
        rise = lift_to_carry(others, base_z, cell)
        found = _turned_slot(state.area, choice, gap, seen_above_table(frame, T), base_z, carry_z, cell, say, rise)
        if found is None:
            state.no_room.append(choice.candidate.middle_xy)
            say(f"passed over: {rig.scene.objects[k].name}: no room for it in a place area the arm can carry it to, "
                f"at any turn of {', '.join(f'{t:g}' for t in PLACE_TURNS_DEG)} deg")
            continue
        slot, turn = found
        attempt = _attempt(rig, choice, k, slot, state.area, popts, result.attempts, run_dir, base_z, carry_z, gap,
                           turn, rise)
        if not attempt.success:
            # remembered, so the next choice differs (a grasp the planner refused too)
            state.failures.append((choice.candidate.middle_xy, choice.tool, choice.turn_deg, not attempt.unplanned,
                                   choice.candidate.look))
        if attempt.unplanned:
            say(f"passed over: {attempt.object} by {attempt.tool}: {attempt.failure_reason}")
            state.unplanned += 1
            if state.unplanned > MAX_UNPLANNED:
                result.stopped_because = f"{state.unplanned} grasps in a row could not be planned"
                return
            continue                     # nothing moved: not an attempt
        state.unplanned = 0
        state.no_room.clear()            # the table and the carry heights changed: each object is looked at again
        if attempt.crushed:
            state.crushed.add(k)
        result.attempt_list.append(attempt)
        result.attempts += 1
        result.successes += int(attempt.success)
        say(f"attempt {attempt.index + 1}: {attempt.object} by {attempt.tool}: "
            + ("placed" if attempt.success else f"failed: {attempt.failure_reason}"))
        if on_attempt is not None:
            on_attempt(attempt)
        if attempt.hardware_fault:
            result.stopped_because = f"a hardware fault: {attempt.failure_reason}"
            return


CARRY_CLEARANCE_M = 0.03     # the carried object's bottom passes this far above the tallest object left


def carry_height_m(choice: ch.Choice, others: list, base_z_m: float, cell) -> float:
    """The TCP height of the carry to the place: the cell's transfer height, or higher, so that the
    object hanging below the TCP (from the grasp down to what it rests on) clears every other
    object seen (its `Candidate.top_z_m`) by CARRY_CLEARANCE_M. At the cell's 0.20 m a bottle held at 0.11 m hung 11 cm
    below the TCP and swept a cube and the cup on it off the pick area (seed 1). At most what the
    workspace allows the flange (tool pointing down)."""
    p = choice.perception
    tallest = max((c.top_z_m for c in others), default=0.0)
    hang = float(p.grasp.position_m[2]) - base_z_m
    flange_above_tcp = float(cell.tool(p.tool).tcp_pose().position_m[2]) if p.tool != "none" else 0.0
    ceiling = cell.workspace.z_m[1] - abs(flange_above_tcp) - 0.02
    return float(min(max(cell.motion.transfer_height_m, tallest + hang + CARRY_CLEARANCE_M), ceiling))


def lift_to_carry(others: list, base_z_m: float, cell) -> bool:
    """Does the lift rise straight to the carry height (`plan_pick`'s lift_to_carry)? Where another
    object's top (`Candidate.top_z_m`) comes within CARRY_CLEARANCE_M of the carried object's bottom
    after the cell's plain lift (its base raised by lift_height_m): the carry rising on the diagonal
    from there would sweep it. A bottle held 11 cm up swept a wooden block standing 10 cm away off
    the table so (seed 1 scene 2). Not always: the straight rise is the longer path, and over 44 of
    seed 1's tables it cost 8 picks/hour for the same objects cleared."""
    tallest = max((c.top_z_m for c in others), default=0.0)
    return tallest + CARRY_CLEARANCE_M > base_z_m + cell.motion.lift_height_m


SLOT_PLANS = 4               # slots whose carry the planner refuses before an object has "no room"
PLACE_STEPS = ("transfer", "place", "retreat", "initial")   # plan steps a slot decides (the rest: the grasp)
REFUSED_NEAR_M = 0.03        # slots this near one the planner refused are passed over too (the same line's trouble)


# Turns about the vertical (deg) an object may be given in the carry so that it fits the place area,
# tried in this order, each over every slot, only when the turns before fit nowhere: a lying bottle
# (up to 30 cm) or a long box fits the areas (27 x 20 cm before the reach cuts them) only along a
# diagonal (3 of 10 benchmark runs of issue 16 ended with one that had no room as it lay). 30 deg
# apart: every heading is within 15 deg of one (the jaws' 180 deg turn covers the rest).
PLACE_TURNS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0)


def _turned_slot(area: PlaceArea, choice: ch.Choice, gap_m, seen, base_z: float, carry_z: float, cell, say,
                 rise: bool = False):
    """(slot, turn) of the first turn of PLACE_TURNS_DEG with a plannable slot (`_plannable_slot`)
    for the object turned so; None when no turn has one."""
    for turn in PLACE_TURNS_DEG:
        own, fingers = _footprint(choice, cell, gap_m, turn)
        slot = _plannable_slot(area, choice, own, fingers, seen, base_z, carry_z, cell, say, turn, rise)
        if slot is not None:
            if turn:
                say(f"turned {turn:g} deg in the carry: no room for it as it lies")
            return slot, turn
    return None


def _plannable_slot(area: PlaceArea, choice: ch.Choice, own, fingers, seen, base_z: float, carry_z: float, cell, say,
                    turn_deg: float = 0.0, rise: bool = False):
    """The first free slot the arm reaches (`slot_reachable`) and the planner plans the carry to,
    the object turned `turn_deg` in the carry (`own`, `fingers`: its footprint so turned), the lift
    straight to the carry height where `rise` (`lift_to_carry`);
    None when there is none within SLOT_PLANS refusals. A refusal at a place step (a singularity on
    the line to a slot the inverse kinematics reaches at both ends: bench scene 8's box by the cup)
    is the slot's fault, not the grasp's: it is not remembered as a failure of the object or tool,
    the next slot is tried. A refusal at a grasp step is left to the attempt (remembered there)."""
    from gripsense.clearing.rig import attempt_cell
    from gripsense.motion.planner import PlanError, plan_pick
    p = choice.perception
    refused: list[np.ndarray] = []
    top = object_top_z_m(p)
    reached: dict[tuple, bool] = {}      # each slot's inverse kinematics once, not once per refusal

    def free(s) -> bool:
        if not all(np.hypot(*(s - r)) > REFUSED_NEAR_M for r in refused):
            return False
        key = (round(float(s[0]), 4), round(float(s[1]), 4))
        if key not in reached:
            reached[key] = slot_reachable(p, s, carry_z, base_z, cell, turn_deg)
        return reached[key]

    for _ in range(SLOT_PLANS):
        slot = area.find_slot(own, seen=seen, clear_xy=fingers, reachable=free)
        if slot is None:
            return None
        try:
            plan_pick(p.grasp, p.tool, attempt_cell(cell, (*slot, 0.0), carry_z), place_position_m=(*slot, 0.0),
                      object_top_z_m=top, object_base_z_m=base_z, place_turn_deg=turn_deg, lift_to_carry=rise)
        except PlanError as exc:
            if exc.pose not in PLACE_STEPS:
                return slot
            say(f"slot ({slot[0]:.3f}, {slot[1]:.3f}) passed over: {exc}")
            refused.append(np.asarray(slot))
            continue
        return slot
    return None


# Extra starts of the inverse kinematics per slot pose (the planner's own: 12, then 36 more): a
# pose out of reach within the joint limits ran all 49, most of a second, for each free slot of the
# areas at each turn, and one benchmark scene's choice took over 20 minutes of wall time. From the
# initial joints alone, over 275 slots for each of three grasps (down, tilted jaws, a tilted cup)
# at two turns, the same slots were reached as with all 49 starts, in an eighth of the time; a slot
# this would miss is passed over, never planned unreachable.
SLOT_IK_SEEDS = 0


def slot_reachable(p, slot_xy, carry_z_m: float, base_z_m: float, cell, turn_deg: float = 0.0) -> bool:
    """Can the arm carry this grasp over `slot_xy` at `carry_z_m` and set it down there, turned
    `turn_deg` about the vertical in the carry? Inverse kinematics of the transfer and place poses
    (the TCP and flange inside [workspace]), the grasp's orientation or turned as the planner may
    turn it (180 deg for the jaws). The Lite 6 reaches 0.44 m from its base low down but 0.33-0.40 m
    at carry height: a slot beyond was refused by the planner after it was chosen, and chosen again
    at the next try (it was still the first free one)."""
    from scipy.spatial.transform import Rotation

    from gripsense.arm import kinematics
    from gripsense.arm.pose import Pose
    from gripsense.arm.safety import pose_violation
    tcp = cell.tool(p.tool).tcp_pose()
    grasp_z = float(p.grasp.position_m[2])
    set_down_z = grasp_z - base_z_m + cell.place.release_clearance_m
    transfer_z = max(carry_z_m, grasp_z + cell.motion.lift_height_m, set_down_z + cell.motion.lift_height_m)   # as plan_pick
    turned = turned_grasp(p.grasp, turn_deg).rotation
    for turn in (0.0, 180.0):
        rot = turned * Rotation.from_euler("z", turn, degrees=True)
        try:
            for z in (transfer_z, set_down_z):
                pose = Pose(np.array([slot_xy[0], slot_xy[1], z]), rot)
                # the flange inside [workspace] too: a tilted grasp's flange stands off the TCP, and by the
                # base's side (x 0) the planner refused such slots one by one, spending SLOT_PLANS
                if pose_violation(pose, pose @ tcp.inverse(), cell.workspace):
                    raise kinematics.UnreachableError("outside the workspace")
                kinematics.inverse_kinematics(pose, tcp, seed_rad=np.radians(cell.arm.initial_joints_deg),
                                              extra_seeds=SLOT_IK_SEEDS)
        except kinematics.UnreachableError:
            continue
        return True
    return False


def jaw_gap_m(choice: ch.Choice, cell) -> float | None:
    """The gap the jaws open to for the chosen grasp (`gripper.jaw_opening_m` at its width); None for the cup."""
    p = choice.perception
    if p.tool != "parallel":
        return None
    return jaw_opening_m(p.grasp_info["closing_width_m"], cell.gripper.jaw())


def _footprint(choice: ch.Choice, cell, gap_m: float | None = None,
               turn_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray | None]:
    """What the set-down needs free at the slot, relative to the grasp: the object's outline
    (dilated), and for the jaws the open fingers (open to `gap_m`, None: fully), which come down
    beside it and open there; both turned `turn_deg` about the vertical, as the carry turns them."""
    p = choice.perception
    fingers = fingers_outline(turned_grasp(p.grasp, turn_deg), cell.gripper.jaw(), gap_m) if p.tool == "parallel" else None
    return outline(turned_about(p.cloud, p.grasp.position_m, turn_deg), p.grasp.position_m), fingers


def _capture(rig, popts, say):
    from gripsense.camera.mount import camera_pose
    _go_initial(rig, popts, say)
    T = camera_pose(rig.arm.get_flange_pose().as_matrix(), rig.T_flange_camera)
    if not rig.simulated:
        return rig.camera(T).capture(), T, None
    render = rig.camera(T).capture_render()
    return render.frame, T, render.owner


def _track(rig, cands: list, result: ClearResult) -> list[int]:
    """The bench: each object the capture found gets its id (by where it lies); the first capture's count is `objects`."""
    if result.objects == 0 and result.attempts == 0:
        result.objects = len(cands)
    return rig.track([c.middle_xy for c in cands])


def _not_crushed(cands: list, owner: np.ndarray, rig, state: _State, say) -> list:
    """The candidates less the objects crushed earlier in the run: a damaged object is left where
    it lies, reported, and counts as not cleared (another grip would only damage it more)."""
    if not state.crushed:
        return cands
    keep = []
    for c in cands:
        k = _which(owner, c.mask, rig)
        if k in state.crushed:
            say(f"passed over: {rig.scene.objects[k].name}: crushed in an earlier attempt, left where it lies")
        else:
            keep.append(c)
    return keep


AIM_RADIUS_M = 0.015         # `_which`: the mask's points this near the grasp's approach line are what it is aimed at


def _which(owner: np.ndarray, mask: np.ndarray, rig, aim=None) -> int:
    """The scene object the chosen mask shows (the world's truth: which body the pixels hit), for the judge.

    `aim` (frame, T_base_camera, grasp Pose): the object the grasp is aimed at, of the mask's pixels
    whose points lie within AIM_RADIUS_M of its approach line, where any do. A mask over two objects
    (a wooden block standing on a box of its colour) holds more of the one below, while the grasp
    takes the top one: the box was judged (untouched: "placed") and the block, carried to the place
    area, counted as dropped outside (bench seed 1 scene 0; 2 of that run's 50 tables)."""
    hits = owner[mask]
    if aim is not None:
        near = _near_approach(mask, *aim)
        if near is not None and np.any(owner[near] > 0):
            hits = owner[near]
    hits = hits[hits > 0]
    if len(hits) == 0:
        raise InputError("the chosen mask shows no object in the world: the segmenter and the world disagree")
    return rig.order[int(np.bincount(hits).argmax()) - 1]


def _near_approach(mask: np.ndarray, frame, T_base_camera: np.ndarray, grasp) -> np.ndarray | None:
    """The pixels of `mask` whose points (the frame's depth, in the base frame) lie within
    AIM_RADIUS_M of the grasp's approach line (through its position, along its TCP z); None when none do."""
    from gripsense.perception.pointcloud import deproject, transform_points
    with np.errstate(invalid="ignore"):
        valid = mask & np.isfinite(frame.depth_m) & (frame.depth_m > 0)
    pts = transform_points(T_base_camera, deproject(frame.depth_m, valid, frame.intrinsics))
    a = grasp.rotation.as_matrix()[:, 2]
    d = pts - np.asarray(grasp.position_m, float)
    close = np.linalg.norm(d - np.outer(d @ a, a), axis=1) <= AIM_RADIUS_M
    if not close.any():
        return None
    near = np.zeros_like(valid)
    v, u = np.nonzero(valid)                # deproject's order: the same pixels, the same order
    near[v[close], u[close]] = True
    return near


def _attempt(rig, choice: ch.Choice, k: int, slot, area: PlaceArea, popts, index: int, run_dir,
             base_z_m: float = 0.0, carry_z_m: float | None = None, gap_m: float | None = None,
             turn_deg: float = 0.0, rise: bool = False) -> Attempt:
    """One pick of scene object k with the chosen grasp, set down at `slot`: at the grasp's height
    above `base_z_m` (what it rests on, `place.support_height_m`), so it meets the table there; the
    jaws open to `gap_m` (None: the board's own open angle); turned `turn_deg` about the vertical
    in the carry; `rise`: the lift goes straight up to the carry height (`lift_to_carry`)."""
    p = choice.perception
    # its middle comes to rest where it lay from the grasp, turned with it about the TCP's vertical
    rest_xy = turned_about(choice.candidate.middle_xy, p.grasp.position_m, turn_deg) \
        - p.grasp.position_m[:2] + np.asarray(slot, float)[:2]
    rig.begin_attempt(k, (float(slot[0]), float(slot[1]), 0.0), carry_z_m, rest_xy_m=rest_xy)
    obj = rig.scene.objects[k]
    result = PickResult(success=False, object=obj.name, seed=popts.seed)
    result.tool, result.grasp_pose, result.vacuum = p.tool, p.grasp_info, p.decision.to_dict()
    progress = TimedProgress(rig.clock.now)
    t_start = rig.clock.now()
    try:
        result.grasp_pose["support_height_m"] = round(base_z_m, 4)
        result.grasp_pose["carry_height_m"] = round(rig.cell.motion.transfer_height_m, 4)
        result.grasp_pose["place_turn_deg"] = float(turn_deg)
        _execute(rig, rig.cell, p, popts, result, progress, object_base_z_m=base_z_m, jaw_gap_m=gap_m,
                 place_turn_deg=turn_deg, lift_to_carry=rise)
    except GripsenseError as exc:
        result.failure_reason = str(exc)
        result.hardware_fault = isinstance(exc, HardwareError)
        rig.arm.stop()
    if not result.plan:
        return Attempt(index, obj.name, k, p.tool, False, result.failure_reason, round(t_start, 3),
                       round(t_start, 3), unplanned=True)
    truth = rig.outcome()
    result.outcome.update(truth)
    rig.read_poses()
    success = bool(result.success)
    if success and rig.on_table(k) is False:          # None on the bench: not seen
        success, result.failure_reason = False, "placed on top of another object (stacked)"
    if success or result.held_at_set_down:
        # a failed pick still holding it as the set-down began lost it over its slot, where it lies: the
        # next object set down there was pressed onto it (a cup dropped at its slot, then a prism and a
        # block each pressed onto the one before, up to 343 N, their seals broken; bench seed 1 scene 42)
        area.take(outline(turned_about(p.cloud, p.grasp.position_m, turn_deg), p.grasp.position_m, gap_m=0.0), slot,
                  placed=success)
    if run_dir is not None:
        from gripsense.pipeline.report import write_run
        write_run(run_dir / f"attempt-{index + 1:02d}", result, p, progress, rig.session)
    return Attempt(index, obj.name, k, p.tool, success, None if success else result.failure_reason, round(t_start, 3),
                   round(rig.clock.now(), 3), bool(truth.get("dropped")), bool(truth.get("crushed")),
                   hardware_fault=bool(result.hardware_fault),
                   stages_s=stage_times(progress.marks, t_start, rig.clock.now()))


def _tally(result: ClearResult, rig, area: PlaceArea, cell) -> None:
    """Cleared: placed by a successful attempt and in a place area. Dropped outside: neither in the
    pick area nor cleared (pushed into a place area without being placed counts here: the second
    area beside the pick area's other edge would otherwise count an object pushed off as cleared)."""
    (x0, x1), (y0, y1) = cell.pick_area.x_m, cell.pick_area.y_m
    placed = {a.object_id for a in result.attempt_list if a.success}
    for k, obj in enumerate(rig.scene.objects):
        xy = rig.object_middle_xy(k)
        if x0 - ch.AREA_SLACK_M <= xy[0] <= x1 + ch.AREA_SLACK_M and y0 - ch.AREA_SLACK_M <= xy[1] <= y1 + ch.AREA_SLACK_M:
            where = "pick"
        elif area.contains(xy) and k in placed:
            where = "place"
            result.cleared += 1
        else:
            where = "elsewhere"
            result.dropped_outside += 1
        result.final.append({"id": k, "name": obj.name, "where": where, "xy_m": [round(float(v), 4) for v in xy]})
    result.crushed = sum(a.crushed for a in result.attempt_list)


def _tally_bench(result: ClearResult, rig, area: PlaceArea, cell) -> None:
    """The bench sees only the pick area: an object the last capture still finds there is left; one
    gone after an attempt the pick judged a success is placed (cleared); one gone otherwise went
    elsewhere (dropped or pushed off)."""
    placed = {a.object_id for a in result.attempt_list if a.success}
    for obj in rig.scene.objects:
        where = "pick" if rig.still_in_pick_area(obj.id) else "place" if obj.id in placed else "elsewhere"
        result.cleared += where == "place"
        result.dropped_outside += where == "elsewhere"
        xy = rig.last_seen_xy(obj.id)
        result.final.append({"id": obj.id, "name": obj.name, "where": where, "xy_m": [round(float(v), 4) for v in xy]})
    result.crushed = sum(a.crushed for a in result.attempt_list)


def write_clear_run(run_dir: Path, result: ClearResult, pictures: dict, say) -> None:
    """summary.csv, report.json, before/after pictures and the attempts-over-time plot."""
    import json
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / "summary.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["attempt", "object", "object_id", "tool", "success", "t_start_s", "t_end_s", "failure_reason"])
        for a in result.attempt_list:
            w.writerow([a.index + 1, a.object, a.object_id, a.tool, int(a.success), a.t_start_s, a.t_end_s,
                        a.failure_reason or ""])
    (run_dir / "report.json").write_text(json.dumps(result.to_dict(), indent=1) + "\n")
    (run_dir / "log.txt").write_text("\n".join(say.lines) + "\n")
    from gripsense.figures import save
    import matplotlib.pyplot as plt
    for name, img in pictures.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        ax.imshow(img)
        ax.set_title(f"{name}: {result.objects} objects" if name == "before" else
                     f"after: {result.cleared} cleared in {result.attempts} attempts")
        ax.axis("off")
        save(fig, run_dir / f"{name}.png", dpi=80)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    t = [a.t_end_s / 60 for a in result.attempt_list]
    ax.step([0] + t, [0] + list(np.cumsum([a.success for a in result.attempt_list])), where="post", label="objects placed")
    ax.scatter(t, [i + 1 for i in range(len(t))], c=["tab:green" if a.success else "tab:red" for a in result.attempt_list],
               s=18, label="attempts (green: success)")
    ax.set_xlabel("simulated arm time (min)")
    ax.set_ylabel("count")
    ax.set_title(f"{result.picks_per_hour:.0f} picks/hour, {result.successes}/{result.attempts} attempts succeeded")
    ax.legend(loc="upper left")
    fig.tight_layout()
    save(fig, run_dir / "attempts.png", dpi=100)
