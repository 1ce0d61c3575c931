"""One pick, on the bench or in simulation: capture, mask, cloud, decide, plan, execute, place."""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripsense.arm.pose import Pose
from gripsense.config.cell import load_cell
from gripsense.errors import GripsenseError, HardwareError, InputError
from gripsense.motion.planner import PlanError
from gripsense.pipeline.perceive import NoObjectFound, Perception, perceive
from gripsense.pipeline.recapture import MAX_RECAPTURES
from gripsense.pipeline.result import PickResult
from gripsense.pipeline.rig import HOLDING_STEPS, BenchRig, SimRig
from gripsense.pipeline.scenario import draw_scenario
from gripsense.pipeline.stages import Progress, timed

ARM_STATES = ("initial", "waypoint", "grasp", "lift", "place")   # the paper's five states
INITIAL_TOLERANCE_RAD = np.radians(0.5)   # closer than this on every joint is "at the initial pose"
PREOPEN_STEPS = ("pre-grasp", "grasp")    # the jaws narrow to jaw_gap_m as the first of these starts


class StoppedByUser(InputError):
    """Step mode: the person at the bench said no before an arm state."""


# The verdicts `_failure` and `_execute` give, named so that the experiment's failure-cause table
# (experiment.FAILURE_CAUSES) matches these exact strings rather than copies of them.
REASON_DROPPED = "the object slipped out of the gripper and fell"
REASON_LEFT_JAWS = "the forces vanished while carrying: the object left the jaws"
REASON_CRUSHED = "the object was crushed"
REASON_VACUUM_LEAK = "the vacuum seal leaked while carrying"
REASON_NOT_LIFTED = "the object never left the table"


@dataclass
class PickOptions:
    """What `gripsense pick` was asked to do."""

    sim: bool = False
    object: str = "bottle"
    seed: int = 0
    firmware: str = "emulator"          # simulation only: "emulator", "simavr" or "native"
    cell: str | None = None             # cell TOML; None = the packaged example (simulation)
    run_dir: str | None = None          # write report, traces, plots and log here
    compensation: bool = True           # False: the ablation, the board never compensates
    randomise: bool = True              # simulation: randomise mass and friction (scenario.py)
    detector: str | None = None         # Mask R-CNN checkpoint; None = the depth segmenter
    grasp_model: str | None = None      # grasp checkpoint or "pca"; None = the shipped PointNet++
    quiet: bool = False
    profile: str = "realistic"          # simulation: bench-error profile, recorded in the scenario (scenario.py)
    physics: str = "mujoco"             # simulation: "mujoco" (world_rig.py, the default) or "vertical" (emulator/physics.py)
    dry_run: bool = False               # capture, perceive and plan where the arm is; draw the plan; move nothing
    # Step mode: called with (state name, pose) before each of the five arm states' motion; False stops the pick.
    confirm: Callable[[str, Pose], bool] | None = None
    rerun: str | None = None            # also write a Rerun recording (.rrd) of the whole pick here


def run_pick(opts: PickOptions, on_rig=None, scenario=None) -> PickResult:
    """Run one pick; hardware faults stop the arm, leave the gripper holding, and end up in the result.

    `on_rig(rig)` is called once the hardware is up (tests use it to inject real faults).
    `scenario` (simulation only) replaces the drawn `Scenario` (tests: an object at a chosen
    place, e.g. partly out of view)."""
    progress = Progress(opts.quiet)
    if opts.sim:
        from gripsense.pipeline.scenario import check_object
        from gripsense.pipeline.world_rig import check_object_physics, check_physics
        check_physics(opts.physics)      # a bad name is refused before anything starts, as a bad object is
        check_object(opts.object)        # a clear error for a bad name before anything starts
        check_object_physics([opts.object], opts.physics)
    cell = load_cell(opts.cell)
    result = PickResult(success=False, object=opts.object if opts.sim else "unknown", seed=opts.seed if opts.sim else None,
                        dry_run=opts.dry_run)
    perception: Perception | None = None
    plan = None
    rig = None
    interrupted: KeyboardInterrupt | None = None
    t_start = time.perf_counter()
    with ExitStack() as stack:
        try:
            with timed(result.timings_s, "setup"):
                if opts.sim:
                    if scenario is None:
                        scenario = draw_scenario(opts.object, opts.seed, (cell.pick_area.x_m, cell.pick_area.y_m),
                                                 randomise_physics=opts.randomise, profile=opts.profile)
                    if opts.physics == "mujoco":
                        from gripsense.pipeline.world_rig import WorldRig
                        rig = WorldRig(cell, scenario, stack, firmware=opts.firmware)
                    else:
                        rig = SimRig(cell, scenario, stack, firmware=opts.firmware)
                    result.outcome["scenario"] = scenario.to_dict()
                else:
                    rig = BenchRig(cell, stack)
            if on_rig is not None:
                on_rig(rig)
            perception = _perceive(rig, opts, result, progress)
            if perception is not None and perception.tool != "none":
                plan = _execute(rig, cell, perception, opts, result, progress)
        except GripsenseError as exc:
            result.failure_reason = str(exc)
            result.hardware_fault = isinstance(exc, HardwareError)
            progress(f"stopped: {exc}")
            _stop_safely(rig, progress)
        except KeyboardInterrupt as exc:
            result.failure_reason = "interrupted by the user (Ctrl-C)"
            progress("interrupted: stopping the arm")
            _stop_safely(rig, progress)
            interrupted = exc
        finally:
            if rig is not None and rig.simulated:
                result.outcome.update(rig.outcome())
            result.board_status = getattr(rig, "board_status", None)
            result.timings_s["total"] = time.perf_counter() - t_start
    session = getattr(rig, "session", None)
    if opts.run_dir:
        # written on Ctrl-C too: what the pick saw and did up to the interrupt, with the reason
        from gripsense.pipeline.report import write_run
        result.run_dir = str(write_run(Path(opts.run_dir), result, perception, progress, session))
        if plan is not None:
            from gripsense.motion.plot import plot_plan
            plot_plan(plan, cell, Path(opts.run_dir) / "plan.png")
    if opts.rerun:
        from gripsense.pipeline.rerun_record import write_rerun
        write_rerun(opts.rerun, result, perception, session)
    if interrupted is not None:
        raise interrupted
    return result


def _stop_safely(rig, progress) -> None:
    """On any fault: stop the arm where it is; the gripper keeps whatever it holds."""
    if rig is None:
        return
    try:
        rig.arm.stop()
        progress("arm stopped; the gripper keeps its grip")
    except GripsenseError as exc:
        progress(f"could not stop the arm: {exc}")


def _perceive(rig, opts, result: PickResult, progress) -> Perception | None:
    from gripsense.camera.mount import camera_pose
    from gripsense.perception.segment import segment_target
    if opts.dry_run:
        _say_where(rig, progress)
    else:
        _go_initial(rig, opts, progress)
    with timed(result.timings_s, "capture"):
        progress("initial: capturing the scene")
        T_base_camera = camera_pose(rig.arm.get_flange_pose().as_matrix(), rig.T_flange_camera)
        camera = rig.camera(T_base_camera)
        frame = camera.capture()
    result.states.append({"name": "initial", "t_s": round(rig.clock.now(), 3),
                          "pose": rig.arm.get_pose().to_dict()})
    with timed(result.timings_s, "mask"):
        tm = segment_target(frame, checkpoint=opts.detector)
    _record_capture(result, rig, T_base_camera, tm)
    # Beyond the paper: a target cut by the image edge is seen again from over its hidden part.
    # A dry run moves nothing, not even the camera over a cut target: it decides on what is in view.
    while tm.cut_by_edge and len(result.captures) <= MAX_RECAPTURES and not opts.dry_run:
        with timed(result.timings_s, "recapture"):
            T_base_camera, frame = _recapture(rig, frame, tm.mask, T_base_camera, progress,
                                              capture_number=len(result.captures) + 1)
        with timed(result.timings_s, "mask"):
            tm = segment_target(frame, checkpoint=opts.detector)
        _record_capture(result, rig, T_base_camera, tm)
        progress(f"capture {len(result.captures)}: the target has {int(tm.mask.sum())} pixels"
                 + (", still cut by the image edge" if tm.cut_by_edge else ", all in view"))
    if tm.cut_by_edge:
        progress("dry run: the target is cut by the image edge; deciding on what is in view (nothing moves)"
                 if opts.dry_run else
                 f"the target is still cut by the image edge after {MAX_RECAPTURES} recaptures: deciding on what is in view")
    try:
        p = perceive(frame, T_base_camera, result.timings_s, detector=opts.detector, grasp_model=opts.grasp_model,
                     jaw=rig.cell.gripper.jaw(), mask=tm.mask)
    except NoObjectFound as exc:
        result.failure_reason = str(exc)
        progress(str(exc))
        return None
    result.vacuum = p.decision.to_dict()
    if p.tool == "none":                 # nothing can take it: say why, move nothing
        result.failure_reason = p.reason
        progress(p.reason)
        return p
    result.tool = p.tool
    result.grasp_pose = p.grasp_info
    why = (f"flat circle {p.decision.diameter_m * 100:.2f} cm >= {p.decision.threshold_m * 100:.1f} cm"
           if p.decision.suitable else p.decision.reason)
    progress(f"decision: {p.tool} ({why}); grasp at "
             f"({', '.join(f'{v:.3f}' for v in p.grasp.position_m)}) m from {p.grasp_info['source']}")
    return p


def _initial_joints(rig) -> np.ndarray:
    return np.radians(rig.cell.arm.initial_joints_deg)


def _at_initial(rig) -> bool:
    return float(np.max(np.abs(rig.arm.get_joints() - _initial_joints(rig)))) < INITIAL_TOLERANCE_RAD


def _go_initial(rig, opts, progress) -> None:
    """Capture from the initial pose, as the paper does: the arm goes there first (checked, as every move)."""
    if _at_initial(rig):
        return
    from gripsense.arm import kinematics
    _confirm(opts, "initial", kinematics.forward_kinematics(_initial_joints(rig), rig.arm.tool.tcp_pose()))
    progress("initial: moving to the initial pose")
    rig.arm.move_joints(_initial_joints(rig))


def _say_where(rig, progress) -> None:
    if not _at_initial(rig):
        progress("dry run: the arm is not at the initial pose; capturing from where it is (nothing moves)")


def _confirm(opts, state: str, pose: Pose) -> None:
    """Step mode: ask before the arm moves into `state`; a no stops the pick where it is."""
    if opts.confirm is not None and not opts.confirm(state, pose):
        raise StoppedByUser(f"stopped by the user before the {state} state; the arm is where it was")


def _record_capture(result: PickResult, rig, T_base_camera, tm) -> None:
    result.captures.append({"t_s": round(rig.clock.now(), 3),
                            "camera_position_m": [round(float(v), 5) for v in T_base_camera[:3, 3]],
                            "mask_px": int(tm.mask.sum()), "cut_by_edge": bool(tm.cut_by_edge)})


RECAPTURE_PARTIAL = (1.0, 0.75, 0.5)


def _recapture(rig, frame, mask, T_base_camera, progress, capture_number: int):
    """Slide the camera over the target's hidden part (same height and orientation), capture again.

    Returns (T_base_camera, frame) of the new capture. Where the whole slide is outside the
    workspace or out of reach, the longest part of it that is not (RECAPTURE_PARTIAL); where none
    is, the pick ends with the reason, before anything moves."""
    from gripsense.arm import kinematics
    from gripsense.arm.errors import UnsafeMotionError
    from gripsense.camera.mount import camera_pose
    from gripsense.pipeline.recapture import recapture_view

    view = recapture_view(frame, mask, T_base_camera)

    def where(shift):
        return (f"{np.linalg.norm(shift) * 1000:.0f} mm (by {', '.join(f'{v * 1000:+.0f}' for v in shift[:2])} mm "
                f"in x, y) to look at ({', '.join(f'{v:.3f}' for v in view.aim_base_m[:2])}) m")

    # The whole slide, or as much of it as the arm reaches (RECAPTURE_PARTIAL): a long object
    # near the reach's edge is seen better from part of the way than not at all; the next
    # capture says whether it is still cut.
    first_error = None
    for part in RECAPTURE_PARTIAL:
        shift = view.shift_m * part
        target = rig.arm.get_pose().translated(shift)       # the flange and the camera slide by the same vector
        try:
            rig.arm.check_line(target)
            kinematics.inverse_kinematics(target, rig.arm.tool.tcp_pose(), seed_rad=rig.arm.get_joints())
            break
        except (UnsafeMotionError, kinematics.UnreachableError) as exc:
            first_error = first_error or exc
    else:
        raise UnsafeMotionError(f"the target is cut by the image edge and the camera cannot move "
                                f"{where(view.shift_m)} to see all of it: {first_error}") from None
    part_note = "" if part == 1.0 else f" ({part:.0%} of the {np.linalg.norm(view.shift_m) * 1000:.0f} mm it needs: the arm reaches no further)"
    progress(f"the target is cut by the image edge: moving the camera {where(shift)}{part_note} for capture {capture_number}")
    rig.arm.move_linear(target)
    T_new = camera_pose(rig.arm.get_flange_pose().as_matrix(), rig.T_flange_camera)
    return T_new, rig.camera(T_new).capture()


def object_top_z_m(p: Perception) -> float | None:
    """The target's top as the planner takes it (the jaws' retreat clears it): the 99.5th percentile of its cloud."""
    return float(np.percentile(p.cloud[:, 2], 99.5)) if len(p.cloud) else None


def _execute(rig, cell, p: Perception, opts, result: PickResult, progress, object_base_z_m: float = 0.0,
             jaw_gap_m: float | None = None, place_turn_deg: float = 0.0, lift_to_carry: bool = False):
    """Plan the pick and, unless a dry run, carry it out; returns the plan (None when none was found).

    `object_base_z_m`: the height of what the object rests on (0: the table); it is set down at
    the grasp's height above that, so one lifted off a pile meets the table at the place.
    `jaw_gap_m` (clearing: `gripper.jaw_opening_m`): the jaws come down open to this gap and
    release to it (`_preopen_angle`, sent as the pre-grasp move starts); None (`pick`): the board's
    own open angle. `place_turn_deg` (clearing): the object is turned this far about the vertical
    in the carry (`plan_pick`); `lift_to_carry` (clearing): the lift rises straight to the carry
    height, over the other objects (`plan_pick`)."""
    from gripsense.motion.execute import execute_plan
    from gripsense.motion.planner import plan_pick
    from gripsense.pipeline.gripper import GripperSession
    with timed(result.timings_s, "plan"):
        try:
            top_z = object_top_z_m(p)
            plan = plan_pick(p.grasp, p.tool, cell, place_position_m=cell.place.position_m, object_top_z_m=top_z,
                             object_base_z_m=object_base_z_m, place_turn_deg=place_turn_deg,
                             lift_to_carry=lift_to_carry)
        except PlanError as exc:
            result.failure_reason = str(exc)
            progress(str(exc))
            return None
    result.plan = [step.to_dict() for step in plan.steps]
    if opts.dry_run:
        result.failure_reason = None
        progress("dry run: planned " + ", ".join(step.name for step in plan.steps) + "; nothing moved")
        return plan
    # On the bench a board reset or fault stops the arm the moment its event arrives (Arm.stop is
    # safe from any thread); the simulated arm's moves run on this thread and the world with them,
    # so there the check before the next motion (before()) is what stops it.
    session = GripperSession(rig.link, rig.clock, on_alarm=None if rig.simulated else rig.arm.stop)
    rig.session = session
    if not opts.compensation:
        session.disable_compensation()
    rig.link.config_set("holdoff_after_compensation_ms", round(cell.gripper.compensation_holdoff_s * 1000))
    if p.tool == "parallel":
        from gripsense.pipeline.grip_limits import contact_threshold_mn, max_grip_force_mn
        limit_mn, open_container = max_grip_force_mn(p.cloud, cell.gripper)
        first_mn = contact_threshold_mn(open_container, cell)
        # the board refuses a contact threshold at or above its force limit (the last pick's first
        # grip may stand above a cup's): the cell's contact threshold, the limit, then the first grip's
        rig.link.config_set("contact_threshold_mn", round(cell.thresholds.contact_threshold_n * 1000))
        rig.link.config_set("max_grip_force_mn", limit_mn)
        session.contact_threshold_n = cell.thresholds.contact_threshold_n   # a jaw counts as loaded from there
        session.firm_close(first_mn)
        result.grasp_pose["max_grip_force_n"] = limit_mn / 1000.0
        result.grasp_pose["contact_threshold_n"] = first_mn / 1000.0
        if open_container:
            progress(f"grip: looks like an open container, force limit {limit_mn / 1000:.1f} N")
    miss = rig.prepare_grasp(p.tool, p.grasp)
    if miss:
        progress(f"simulation: the planned grasp will miss ({miss})")
    # the angle now (a bad calibration file fails before anything moves), sent as the arm leaves the waypoint
    preopen = _preopen_angle(rig, cell, jaw_gap_m, result) if p.tool == "parallel" and jaw_gap_m is not None else None
    holding = {"on": False}
    marks = {"seal": 0, "place": None, "descent": None}
    # with the jaws narrowed only (`clear`): `pick`, the paper's experiment, keeps its re-grip in place
    recentre = _recentre(rig, cell, p, progress) if preopen is not None else None

    def hold(on: bool) -> None:
        holding["on"] = on
        session.phase = "while carrying" if on else "during the pick"

    def grasp() -> bool:
        session.phase = "while closing the gripper"
        if preopen is not None:
            session.wait_open()           # the jaws narrowed while the arm came down: there by now
        ok = session.close_until_contact(recentre=recentre)
        result.regrips = session.regrips
        result.grasp_pose["first_grip_fallbacks"] = session.firm_fallbacks
        hold(ok)
        progress("grasp: contact, holding" if ok else "grasp: closed without contact")
        return ok

    def release() -> None:
        session.check_board()             # before the release's own sync: never open a reset or faulted board
        rig.before_release()
        session.release()
        hold(False)

    def before(step) -> None:
        session.check_board()             # no further motion once the board reset or faulted
        if preopen is not None and step.name in PREOPEN_STEPS and "sent" not in marks:
            # not before the waypoint: the move there can bring a tall object's top (unseen above the
            # camera's near range) between the fingers from the side, and narrowing fingers met it
            # there (bench scene 1's bottle on a box, knocked over); the jaws take ~0.2 s, the slow
            # descent (0.05 m/s) 1.6 s, so they are narrow before the fingers reach the object
            session.preopen(preopen)
            marks["sent"] = True
        if step.name in ARM_STATES:
            _confirm(opts, step.name, step.pose)
        if step.name == "lift" and p.tool == "parallel" and holding["on"]:
            session.notify_lift()
        if step.name == "place":
            marks["descent"] = session.sample_count()
            marks["descent_event"] = len(session.events)
        if step.motion == "until_seal":
            marks["seal"] = len(session.events)
            hold(True)
        rig.before_step(step, holding["on"] and step.name in HOLDING_STEPS)

    def seal_seen() -> bool:
        rig.seal_poll()
        return session.seal_seen(marks["seal"])

    def after(step) -> None:
        rig.after_step(step)
        session.check_board()             # before the cup lets go at the place, as before the next move
        if step.name == "place":
            if p.tool == "vacuum":
                rig.before_release()
            marks["place"] = len(session.events)

    def reached(text: str) -> None:
        name = text.split(":")[0]
        if name in ARM_STATES and name != "initial":
            result.states.append({"name": name, "t_s": round(rig.clock.now(), 3),
                                  "pose": rig.arm.get_pose().to_dict()})
        progress(text)

    try:
        with timed(result.timings_s, "execute"):
            report = execute_plan(rig.arm, plan, cell, grasp=grasp, release=release, seal_seen=seal_seen,
                                  progress=reached, before_step=before, after_step=after)
            rig.clock.sync()
            session.check_board()         # an event in the last moves fails the pick even once placed
    except HardwareError as exc:
        # a reset or fault of the board is the reason, whatever link error it caused (run_pick stops the arm)
        raise session.board_error(exc) from None
    finally:
        session.close()
        result.events = list(session.events)     # kept for the report even when a fault ends the run
    placed = report.outcome == "placed"
    carried = result.events[marks["seal"]:marks["place"]] if marks["place"] is not None else []
    reasons = _failure(report.outcome, result, p.tool, rig.outcome(), carried)
    lost_before_descent = p.tool == "parallel" and placed and session.lost_while_carrying(
        cell.thresholds.contact_threshold_n, until_sample=marks["descent"])
    if lost_before_descent:
        reasons.append(REASON_LEFT_JAWS)
    if placed and marks["descent"] is not None:
        before_descent = result.events[marks["seal"]:marks["descent_event"]]
        result.held_at_set_down = not (lost_before_descent or
                                       any(e["kind"] == "vacuum_leak" for e in before_descent))
    result.success = placed and not reasons
    if reasons:
        result.failure_reason = "; ".join(reasons)
    progress("placed" if result.success else f"failed: {result.failure_reason}")
    return plan


RECENTRE_MIN_M = 0.002         # a re-grip moves the open jaws at least this far towards the loaded jaw


def _recentre(rig, cell, p: Perception, progress):
    """`GripperSession.close_until_contact`'s `recentre`: before a re-grip the open jaws move along
    their closing axis towards the jaw that carried the object, by half of what the gap at the stop
    (its servo angle, `gripper.servo_model`) exceeded the target's width, the object's offset from
    the TCP. The board stops closing at the first sensor at 0.4 N (the paper's contact), so a grasp
    off-centre by a few mm (the bench errors: hand-eye, intrinsics, up to about 6 mm) held the
    object by one pad; the re-grip at the same place met it the same way (a bottle pushed 8 mm,
    never lifted). At most PREOPEN_CLEARANCE_M in all (the far finger stays off the object coming
    back), and only ever towards the side loaded first: a later re-grip loaded on the other side
    means the close pushed the object, and going back after it pushed a bottle 12 cm (a trial with
    `pick --sim --object bottle --seed 2`, the jaws fully open). `clear` only, with the jaws narrowed."""
    from gripsense.pipeline.gripper import PREOPEN_CLEARANCE_M, servo_model
    model = servo_model(cell, rig.simulated)          # there: the jaws were narrowed with it
    width = p.grasp_info["closing_width_m"]
    moved = {"side": 0, "m": 0.0}

    def recentre(side: int, servo_angle_rad: float) -> None:
        if moved["side"] not in (0, side):
            progress("grasp: the other jaw loaded now; gripping again where the jaws are")
            return
        shift = (float(model.gap_at_angle_m(np.degrees(servo_angle_rad))) - width) / 2.0
        shift = float(np.clip(shift, RECENTRE_MIN_M, PREOPEN_CLEARANCE_M - moved["m"]))
        if shift <= 0.0:
            return
        moved["side"], moved["m"] = side, moved["m"] + shift
        pose = rig.arm.get_pose()
        # the left jaw (FSR channels 0-3) stands on the TCP's +y side (world.scene, the board's wiring)
        progress(f"grasp: one jaw loaded; moving the open jaws {shift * 1000:.1f} mm towards the "
                 f"{'left' if side > 0 else 'right'} one to grip again")
        rig.arm.move_linear(pose.translated(side * shift * pose.axis(1)), cell.motion.slow_speed_m_s)
    return recentre


def _preopen_angle(rig, cell, gap_m: float, result: PickResult) -> int | None:
    """The board's open angle for `gap_m` (`gripper.open_angle_cdeg` on `gripper.servo_model`); the
    report's grasp_pose gets `open_angle_cdeg` and `jaw_opening_m` (the gap that angle gives).
    None on the bench without a servo calibration (nothing is narrowed)."""
    from gripsense.pipeline.gripper import open_angle_cdeg, servo_model
    model = servo_model(cell, rig.simulated)
    if model is None:
        return None
    angle = open_angle_cdeg(model, gap_m, rig.link.config_get("max_servo_angle_cdeg"))
    result.grasp_pose["open_angle_cdeg"] = angle
    result.grasp_pose["jaw_opening_m"] = round(float(model.gap_at_angle_m(angle / 100.0)), 5)
    return angle


def _failure(outcome: str, result: PickResult, tool: str, truth: dict, carried: list[dict]) -> list[str]:
    """Why the pick does not count as a success (the paper: placed, not slipped off, not damaged)."""
    reasons = []
    if outcome != "placed":
        reasons.append(outcome)
    if truth.get("dropped"):
        reasons.append(REASON_DROPPED)
    if truth.get("crushed"):
        reasons.append(REASON_CRUSHED)
    if tool == "vacuum" and any(e["kind"] == "vacuum_leak" for e in carried):
        reasons.append(REASON_VACUUM_LEAK)
    if tool == "parallel" and outcome == "placed" and truth and not truth.get("lifted", True):
        reasons.append(REASON_NOT_LIFTED)
    if truth.get("world_failure"):       # the MuJoCo world only: pushed, left behind, off the place, tipped
        reasons.append(truth["world_failure"])
    return reasons


def check_options(opts: PickOptions) -> None:
    """Refuse contradictory options before anything moves."""
    if not opts.sim and opts.firmware != "emulator":
        raise InputError("--firmware chooses the simulated firmware: use it with --sim")
    if opts.seed < 0:
        raise InputError(f"--seed {opts.seed}: use a non-negative integer")
    from gripsense.pipeline.world_rig import check_physics
    check_physics(opts.physics)
    if not opts.sim and opts.physics != "mujoco":
        raise InputError("--physics chooses the simulated world: use it with --sim")
