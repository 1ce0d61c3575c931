"""The simulated pick on the MuJoCo world (`gripsense pick --sim`, the default `--physics mujoco`): one `gripsense.world.World` with the Lite 6, its camera and the board in the loop.

`WorldRig` has the interface `pipeline.pick.run_pick` uses of `rig.SimRig` (camera, arm, link,
board, clock, prepare_grasp, before/after_step, seal_poll, before_release, outcome), backed by
one MuJoCo scene per trial instead of the vertical physics of `emulator/physics.py`:

- the camera is a `world.camera.WorldCamera` on that world at the pose the host believes (the
  arm's forward kinematics times the cell's hand-eye); the trial's `BenchErrors`, drawn from the
  scenario's profile and seed, are the camera's own and never reach the host;
- the arm is `WorldArm`: the Lite 6's moves are planned as 1 ms joint setpoints by
  `world.arm.Lite6Trajectories` (every sample inside the cell's joint limits and workspace) and
  carried out on the MuJoCo chain, with the board stepping the world 1 ms at a time through the
  whole move (`SimClock.sync`), so the board sees the object while the arm carries it;
- the board is the emulator's `EmulatedBoard` behind the same emu:// link `SimRig` opens (the
  Python firmware), its physics and ADC swapped for the world's by `world.board_loop.attach`;
  or, with `firmware="simavr"` (`--firmware simavr`), the AVR image in simavr behind
  `simavr_board.SimavrPort`, its pins wired to the world after the handshake (as the Python
  board is attached) through `board_loop.WorldAdc` (each millisecond the pulse measured on D11
  into `World.step`, the world's eight FSR counts and pressure count into the simulated ADC),
  rewired with `set_source` when the cup's world is built. The AVR's replies take board time,
  so each move first lets the arm's clock catch up with the board's (`SimClock.catch_up`) and
  its setpoints end on the world with the arm's clock; or, with `firmware="native"`, the
  portable C core (`native_board.NativePort`) on the same pins;
- the outcome is the world's: `World.judge()` at the release (damaged, dropped, pushed, lifted,
  left behind) and, once the arm has retreated, where the object rests relative to the cell's
  place position and whether it still rests as it started (upright: within 15 deg of its start;
  lying or inverted, a family object's rest from the scenario: its axis's angle to the table
  within 15 deg of the start's, measured at its middle rather than its base).

- the arm's bench errors: each move's goal (a line's target pose, a joint move's forward
  kinematics) becomes `bench_errors.arm_pose_reached(goal, errors, rng)` (the TCP offset in the
  tool frame plus a fresh repeatability draw per move) and the world's trajectory goes there,
  while the arm reports the commanded pose and joints to the host, as the real controller does;
- the FSR gains of the world's sensor chain are the trial's `fsr_gains(errors)`;
- the table stands at `true_table_z_m(errors)` (the table plane and the object on it; the host
  believes z = 0), and the servo drives to `servo_target_rad` through its backlash
  (`World(errors=...)`, `gripper.ServoDrive`);
- the board's link has the trial's latency (`EmulatedBoard.set_link_latency(latency_steps)`):
  the host's frames are handled, the board's frames reach the host, that many ms late; a
  request's round trip runs the board on and puts the host's clock forward by as much
  (`WorldClock`).

Every drawn error is applied on the Python board (`outcome.bench_errors.applied`; `not_applied`
is empty). On the AVR image and the native core the link's latency is not (it is the Python
board's `set_link_latency`; the AVR's link has the simulated UART's own timing): `not_applied`
lists it there. The camera renders from the world's flange (where the arm's errors really put
it) times the cell's hand-eye and the trial's hand-eye error (`WorldRig.camera`).
"""

from __future__ import annotations

import math
from contextlib import ExitStack

import numpy as np

from gripsense.arm import kinematics
from gripsense.arm.errors import ArmError
from gripsense.arm.pose import Pose
from gripsense.arm.sim import SimulatedLite6
from gripsense.errors import ConfigError
from gripsense.pipeline.clock import SimClock
from gripsense.pipeline.rig import check_firmware, hand_eye, open_sim_board
from gripsense.pipeline.scenario import Scenario

PHYSICS = ("vertical", "mujoco")
DEFAULT_PHYSICS = "mujoco"          # pick --sim and experiment; vertical stays as the fast reference
                                    # (tests/pipeline/test_pipeline_physics_agreement.py)
# Where the object must come to rest: its base centre (a lying or inverted start: the middle of
# its local z extent, as `Placement`'s x, y) within this of the cell's place position
# (horizontally). An assumption: the paper's yellow circle has no stated size; 30 mm is a third of
# the box's short side, and the release only drops the object from 5 mm, so a carry that kept the
# grasp lands within a few mm (the grasp's own offset from the object's axis included).
PLACE_TOLERANCE_M = 0.03
# Standing as it started: the same tilt rule the world's judge uses for "tipped".
UPRIGHT_TOLERANCE_RAD = math.radians(15.0)
# Which of the trial's bench errors this rig puts into the world (named as in BenchErrors), for the report.
APPLIED_ERRORS = ("hand_eye", "intrinsics", "depth_scale", "arm_repeatability", "tcp_offset", "fsr_gain",
                  "table_height", "servo_backlash", "servo_offset", "link_latency")
NOT_APPLIED_ERRORS = ()
# Drawn moves are logged for plots every this many setpoints (the world itself runs every 1 ms).
LOG_EVERY = 20


def axis_elevation_rad(T_base_object) -> float:
    """The angle of an object's local z axis above the table plane (against gravity): 90 deg upright,
    0 lying on its side, -90 deg upside down."""
    z = np.asarray(T_base_object, float)[:3, 2]
    return float(math.asin(max(-1.0, min(1.0, float(z[2]) / float(np.linalg.norm(z))))))


def check_physics(physics: str) -> str:
    """The physics name, or a one-line error."""
    if physics not in PHYSICS:
        raise ConfigError(f"--physics {physics!r} is unknown: use mujoco (the default) or vertical")
    return physics


def check_object_physics(objects, physics: str) -> None:
    """Family objects (`family`, `family:<group>`) need the MuJoCo world: a one-line error on vertical."""
    from gripsense.pipeline.scenario import is_family
    family = [o for o in objects if is_family(o.strip().lower())]
    if family and physics != "mujoco":
        raise ConfigError(f"{family[0]}: family objects (lying, inverted, any shape) need --physics mujoco; "
                          f"--physics {physics} has the catalogue's upright objects only")


class WorldArm(SimulatedLite6):
    """The simulated Lite 6 whose moves run on the MuJoCo arm of `rig.world`, the board in the loop.

    The interface, the command log and the controller's errors are `SimulatedLite6`'s; only the
    motion differs: each move is planned as 1 ms joint setpoints, handed to the world, and the
    arm's clock advanced by its duration, then `sync()` (the rig's `SimClock.sync`) lets the
    board step the world through it before the move returns, as a blocking move on the real arm
    returns once the controller has finished while the board ran all along."""

    def __init__(self, cell, rig: "WorldRig"):
        super().__init__(cell.arm, cell.tools, cell.workspace)
        self.cell = cell
        self.rig = rig
        self.sync = lambda: None          # set by the rig once its clock exists
        self.catch_up = lambda: None      # SimClock.catch_up: the AVR's replies take board time
        errors = rig._errors
        # arm errors of this trial: off in the ideal profile, where the world goes exactly where
        # the host commands (its joints are the trajectory's, no IK round trip)
        self._arm_errors = errors.arm_repeatability_m > 0.0 or any(v != 0.0 for v in errors.tcp_offset_m)
        self._arm_rng = errors.arm_rng()  # one repeatability draw per move, its own stream
        self.reached: list[tuple[Pose, Pose]] = []   # (commanded, reached) per move, for tests and reports

    # -- planning on the world's arm ----------------------------------------------------------
    def _planner(self):
        """The world's planner with the active tool's TCP (poses given to the arm are that TCP's).

        The world's own drive checks every setpoint again with the tool that is mounted."""
        planner = self.rig.world.arm.planner
        tcp = self.tool.tcp_pose()
        if np.allclose(tcp.as_matrix(), planner.tcp.as_matrix()):
            return planner
        from gripsense.world.arm import Lite6Trajectories
        other = Lite6Trajectories(self.cell, self.rig.world.tool)
        other.tcp = tcp
        return other

    # -- the bench's arm errors ------------------------------------------------------------------
    def _world_q(self) -> np.ndarray:
        """Where the MuJoCo arm's joints are at rest (the host's `_joints` are where it believes they are)."""
        self._settle_world()
        return self.rig.world.arm.q_cmd.copy()

    def _reached(self, commanded: Pose) -> Pose:
        """Where the world's TCP goes for a commanded TCP pose: the trial's TCP offset and a fresh
        repeatability draw per move (`bench_errors.arm_pose_reached`); the host is never told."""
        from gripsense.world.bench_errors import arm_pose_reached
        reached = arm_pose_reached(commanded, self.rig._errors, self._arm_rng)
        self.reached.append((commanded, reached))
        return reached

    def _host_q(self, planner, commanded: Pose, q_world_end) -> np.ndarray:
        """The joints the controller reports at the end of a move: the commanded pose's IK (the
        real controller reports its encoders, which put the nominal TCP at the command)."""
        if not self._arm_errors:
            return np.asarray(q_world_end, float).copy()
        return kinematics.inverse_kinematics(commanded, planner.tcp, seed_rad=q_world_end, extra_seeds=0).joints_rad

    def _run(self, traj, q_host_end, stop_when=None, poll_s: float = 0.02) -> bool:
        """Follow `traj` on the world; with `stop_when`, poll it every `poll_s` and stop there.

        The world follows `traj` (towards the reached pose); the host-facing joints go from where
        the host believed the arm was to `q_host_end` (the command), the world's samples shifted
        by the host-world difference blended from start to end, so the log stays smooth."""
        world = self.rig.world
        self._settle_world()
        self.catch_up()                 # the move starts at the board's time (the world's)
        world.follow(traj)
        t0, n = self._t, len(traj.q_rad) - 1
        dt = traj.dt_s
        off0 = self._joints - traj.q_rad[0]
        off1 = np.asarray(q_host_end, float) - traj.q_rad[-1]

        def host(k):
            s = k / n if n > 0 else 1.0
            return traj.q_rad[k] + (1.0 - s) * off0 + s * off1

        if stop_when is None:
            for k in range(LOG_EVERY, n, LOG_EVERY):       # the trajectory log, for plots
                self._joints, self._t = host(k), t0 + k * dt
                self._log()
            self._joints, self._t = np.asarray(q_host_end, float).copy(), t0 + n * dt
            self._log()
            self.sync()
            self._settle_world()
            return False
        per_poll = max(1, int(round(poll_s / dt)))
        k = 0
        while k < n:
            k = min(n, k + per_poll)
            self._joints, self._t = host(k), t0 + k * dt
            self._log()
            self.sync()                 # the world (and the board) at the arm's time
            if stop_when():
                world.arm.stop()
                self._joints = host(k)
                self.stop()
                return True
        self._joints = np.asarray(q_host_end, float).copy()
        self._settle_world()
        return False

    def _settle_world(self) -> None:
        """A move's last setpoint may still be ahead of the board by a rounding of the clock:
        let the board step the world until the arm there is at rest (at most a few ms)."""
        for _ in range(5):
            if not self.rig.world.arm.moving:
                return
            self._t += 0.001
            self.sync()
        if self.rig.world.arm.moving:
            raise ArmError("world arm: the world did not finish the previous move with the arm's clock", code=1)

    def _move_linear(self, pose: Pose, speed_m_s: float, accel_m_s2: float, wait: bool) -> None:
        self._require()
        self.commands.append(("move_linear", pose))
        planner = self._planner()
        traj = planner.linear_move(self._world_q(), self._reached(pose), speed_m_s, accel_m_s2)
        self._run(traj, self._host_q(planner, pose, traj.q_rad[-1]))

    def _move_linear_until(self, pose, speed_m_s, accel_m_s2, stop_when, poll_s) -> bool:
        self._require()
        self.commands.append(("move_linear_until", pose))
        if stop_when():                 # the condition may already hold before the arm moves
            return True
        planner = self._planner()
        traj = planner.linear_move(self._world_q(), self._reached(pose), speed_m_s, accel_m_s2)
        return self._run(traj, self._host_q(planner, pose, traj.q_rad[-1]), stop_when, poll_s)

    def _move_joints(self, joints_rad, speed_rad_s, accel_rad_s2, wait) -> None:
        self._require()
        self.commands.append(("move_joints", joints_rad.copy()))
        self._tcp_between = None
        planner = self._planner()
        q_goal = np.asarray(joints_rad, float)
        if self._arm_errors:
            # the controller reaches its joint targets as well (or badly) as its Cartesian ones
            reached = self._reached(planner.tcp_pose(q_goal))
            q_goal = kinematics.inverse_kinematics(reached, planner.tcp, seed_rad=q_goal, extra_seeds=0).joints_rad
        self._run(planner.joint_move(self._world_q(), q_goal, speed_rad_s, accel_rad_s2), joints_rad)

    def set_vacuum(self, on: bool) -> None:
        super().set_vacuum(on)
        if self.rig.world.cup is not None:      # the pump is the arm's (the Lite 6 vacuum output)
            self.rig.world.set_vacuum(on)

    def stop(self) -> None:
        super().stop()
        world = self.rig.world
        if world is not None and world.arm is not None and world.arm.moving:
            world.arm.stop()
            self._joints = world.arm.q_cmd.copy()


class WorldClock(SimClock):
    """`SimClock` for a board behind a latent link (`EmulatedBoard.set_link_latency`).

    A request's round trip runs the board on by twice the latency inside the request, and the
    rig puts the host's (the arm's) clock forward by as much (`board_ran`). The heartbeat after
    each chunk is the simulation's barrier (every frame the link has delivered so far has been
    dispatched once it is answered): it skips the link's delay (`EmulatedBoard.immediate`), as the
    bench's heartbeats come from their own thread and cost the pick no time."""

    def board_ran(self, seconds: float) -> None:
        self._board_t += seconds

    def sync(self) -> None:
        board = getattr(getattr(self.board, "port", None), "board", None)
        if board is None or not board.latency_samples:
            return super().sync()
        with board.immediate():
            super().sync()


class WorldRig:
    """The simulated pick on one MuJoCo world: its arm, its camera, the board (Python or the AVR image) on it."""

    simulated = True

    def __init__(self, cell, scenario: Scenario, stack: ExitStack, firmware: str = "emulator"):
        from gripsense.camera.synthetic import Placement
        from gripsense.world import bench_errors
        from gripsense.world.world import with_physics
        self.firmware = check_firmware(firmware)
        self.cell, self.scenario = cell, scenario
        self.spec = with_physics(scenario.spec, mass_kg=float(scenario.mass_kg), friction_mu=float(scenario.mu))
        self.placement = Placement(self.spec, scenario.x_m, scenario.y_m, scenario.yaw_rad, scenario.rest,
                                   scenario.tilt_rad, scenario.tilt_azimuth_rad)
        # how far its axis rises above the table at the start (90 deg upright, 0 lying, -90 inverted):
        # what "rests as it started" compares for a start other than upright
        self._start_elevation_rad = axis_elevation_rad(self.placement.T_base_object)
        self.T_flange_camera = hand_eye(cell)
        # The bench's errors for this trial: the world's (the camera renders with them); the host never reads them.
        self._errors = bench_errors.draw(scenario.profile, scenario.seed)
        self.world = None
        self.tool = None
        self.arm = WorldArm(cell, self)
        self._build_world("parallel")       # the camera needs a world before the tool is chosen
        stack.enter_context(self.arm)
        # Every board boots and shakes hands on the vertical physics with no object, then is wired
        # to this world: the world's first millisecond is the same one for all three (the AVR's
        # replies still step it a few ms more).
        self.board, self.link = open_sim_board(firmware, scenario, stack)
        self.clock = WorldClock(self.arm, self.board, self.link)
        self._attach()
        self.arm.sync = self.clock.sync
        self.arm.catch_up = self.clock.catch_up
        self._begin_trial()
        self.session = None

    def _begin_trial(self) -> None:
        """What one pick tracks about its object, from the start (a clearing run starts one per attempt)."""
        self._camera = None
        self._at_release = None
        self._held_from = None
        self._slide_m = 0.0

    # -- the world ------------------------------------------------------------------------------
    def _build_world(self, tool: str) -> None:
        from gripsense.world.world import World
        # the world's arm stands where it really is (with the bench's arm errors, not where the host believes)
        q = self.arm._joints.copy() if self.world is None else self.world.arm.q_cmd.copy()
        self.world = World(self.placement, tool=tool, seed=self.scenario.seed, arm=True, cell=self.cell, joints_rad=q,
                           errors=self._errors)
        self._world_tool = tool

    def _attach(self) -> None:
        """Wire the board to the current world: the Python board's physics and ADC swapped
        (`board_loop.attach`), or the AVR image's pins (`SimavrPort.set_source`)."""
        if self.firmware in ("simavr", "native"):
            from gripsense.world.board_loop import WorldAdc
            self.board.set_source(WorldAdc.for_board(self.world, self.firmware))
            return
        from gripsense.world.board_loop import attach
        board = self.board.port.board
        attach(board, self.world)
        # the link's latency: the host's frames reach the board late, the board's reach the host late
        from gripsense.world.bench_errors import latency_steps
        n = latency_steps(self._errors)
        if n or board.latency_samples:
            board.set_link_latency(n, on_wait=self._waited if n else None)

    def _applied(self) -> dict:
        """Which bench errors this trial's world and board used: the link's latency is the Python board's only."""
        if self.firmware == "emulator":
            return {"applied": list(APPLIED_ERRORS), "not_applied": list(NOT_APPLIED_ERRORS)}
        board_only = ("link_latency",)
        return {"applied": [e for e in APPLIED_ERRORS if e not in board_only],
                "not_applied": list(NOT_APPLIED_ERRORS) + list(board_only)}

    def _waited(self, seconds: float) -> None:
        """The host waited `seconds` for a reply while the board (and the world) ran on: its clock too."""
        self.arm.sleep(seconds)
        self.clock.board_ran(seconds)

    def camera(self, T_base_camera):
        """The camera where it really is: on the world's flange (which the arm's errors put off the
        commanded pose) at the cell's hand-eye, the trial's hand-eye error on top (`WorldCamera`).
        `T_base_camera` is where the host believes it is; with no arm errors (the ideal profile)
        the two are the same and the believed pose is used as it is."""
        from gripsense.world.camera import WorldCamera
        T = T_base_camera
        if self.arm._arm_errors:
            self.arm._settle_world()
            T = self.world.flange_pose().as_matrix() @ self.T_flange_camera
        if self._camera is None:
            self._camera = WorldCamera(self.world, T, seed=self.scenario.seed, errors=self._errors)
        else:
            self._camera.move_to(T)    # frame k keeps its own noise (a recapture is a new frame)
        return self._camera

    def prepare_grasp(self, tool: str, grasp: Pose) -> str | None:
        """Mount the chosen tool. A scene carries one tool, so the cup gets a world of its own,
        rebuilt at the arm's joints with every object where it is now (`World.carry_over_objects`:
        nothing but gravity has moved it before this point, a body set down on an edge settles). The world, not a
        geometric rule, decides whether the jaws meet the object: nothing to predict here."""
        self.tool = tool
        if tool != self._world_tool:
            old = self.world
            self._build_world(tool)
            self.world.carry_over_objects(old)     # where the object has settled, not where it was put
            self._attach()
            self._camera = None
        return None

    def before_step(self, step, holding: bool) -> None:
        # the world follows the arm by itself; remember where the object sat in the tool when the carry starts
        if holding and self._held_from is None:
            self._held_from = self._object_in_tcp()

    def after_step(self, step) -> None:
        self.seal_poll()

    def seal_poll(self) -> None:
        """Advance the board (and with it the world) to the arm's time."""
        self.clock.sync()

    def before_release(self) -> None:
        """The world's verdict on the carry: the release itself drops the object a few mm, which
        the judge would call a drop."""
        self.clock.sync()
        if self.world is not None and self._at_release is None:
            self._at_release = self.world.judge()
            if self._held_from is not None:
                self._slide_m = float(np.linalg.norm(self._object_in_tcp() - self._held_from))

    def place_target_xy(self) -> np.ndarray:
        """Where the object should come to rest (x, y): the cell's [place] position (a pick places the
        object's base there, grasped over its middle)."""
        return np.asarray(self.cell.place.position_m, float)[:2]

    def _object_in_tcp(self) -> np.ndarray:
        T = np.linalg.inv(self.world.gripper_pose()) @ self.world.object_pose()
        return T[:3, 3].copy()

    def outcome(self) -> dict:
        if self.world is None or self.tool is None:
            return {}
        final = self.world.judge()
        v = self._at_release or final
        T_obj = self.world.object_pose()
        pos = T_obj[:3, 3]
        if not self.scenario.upright:
            # lying or inverted: where it lies is the middle of its local z extent (as Placement's x, y),
            # not its base centre (a lying can's base is half its length from its middle)
            pos = pos + T_obj[:3, 2] * (self.spec.top_height_m / 2)
        place = self.place_target_xy()
        place_error = float(np.hypot(pos[0] - place[0], pos[1] - place[1]))
        pressure = self.world.cup.pressure_pa if self.world.cup is not None else 0.0
        out = {"dropped": bool(v.dropped), "crushed": bool(v.damaged), "lifted": bool(v.lifted),
               "slide_m": round(self._slide_m, 5), "peak_normal_force_n": round(float(v.peak_force_n), 3),
               "object_z_m": round(float(pos[2]), 5), "vacuum_pa": round(float(pressure), 1),
               "physics": "mujoco",
               "bench_errors": {**self._errors.to_dict(), **self._applied()},
               "world": {"ok": bool(v.ok), "reason": v.reason, "pushed": bool(v.pushed),
                         "pushed_m": round(float(v.pushed_m), 5),
                         "tipped": bool(v.tipped), "left_behind": bool(v.left_behind)},
               "place_error_m": round(place_error, 5), "final_tilt_deg": round(math.degrees(final.tilt_rad), 2)}
        if not self.scenario.upright:
            out["rest"] = {"start": self.scenario.rest,
                           "start_axis_elevation_deg": round(math.degrees(self._start_elevation_rad), 2),
                           "final_axis_elevation_deg": round(math.degrees(axis_elevation_rad(self.world.object_pose())), 2)}
        failure = []
        # Jaws closing on an object off their centre push it between them (the linkage couples
        # them): that is how a parallel gripper centres what it grips, not a failure once the
        # object is lifted, carried and placed. A push counts when nothing was lifted after it.
        if v.pushed and not v.lifted:
            failure.append(f"the world: pushed, its centre moved {v.pushed_m * 1000:.0f} mm before it was lifted")
        if v.left_behind:
            failure.append("the world: left behind, the tool touched it and rose without lifting it")
        if v.lifted and self._at_release is not None and not v.dropped:
            failure += self._rest_failure(final)
            if place_error > PLACE_TOLERANCE_M:
                failure.append(f"the world: it rests {place_error * 1000:.0f} mm from the place position "
                               f"(over {PLACE_TOLERANCE_M * 1000:.0f} mm)")
        if failure:
            out["world_failure"] = "; ".join(failure)
        return out

    def _rest_failure(self, final) -> list[str]:
        """Rests as it started. Upright starts: its axis within UPRIGHT_TOLERANCE_RAD of where it
        started (the world's tilt, as before). Other starts (lying, inverted): its axis's elevation
        above the table within the same tolerance of the start's, whatever it turned about the
        vertical or about its own axis (a lying can that rolled a little still lies). A sphere
        (the paper's ball too) has no orientation to keep: any way up is the same rest, and a
        ball set down that rolls a few degrees is placed (its position is still judged)."""
        if self.spec.shape == "sphere":
            return []
        if self.scenario.upright:
            if final.tilt_rad > UPRIGHT_TOLERANCE_RAD:
                return [f"the world: not standing at the place, tilted {math.degrees(final.tilt_rad):.0f} deg"]
            return []
        now = axis_elevation_rad(self.world.object_pose())
        if abs(now - self._start_elevation_rad) > UPRIGHT_TOLERANCE_RAD:
            return [f"the world: not resting at the place as it started ({self.scenario.rest}): its axis at "
                    f"{math.degrees(now):.0f} deg to the table, {math.degrees(self._start_elevation_rad):.0f} deg at "
                    "the start"]
        return []
