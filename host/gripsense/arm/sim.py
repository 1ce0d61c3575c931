"""Simulated Lite 6: modified-DH kinematics, IK within joint limits, trapezoidal motion in simulated time.

It behaves like the controller where a pick can tell: straight lines of the TCP with slerped
orientation at the commanded speed and acceleration, an IK failure or a joint-limit crossing
on the way stops the arm and raises the controller's error (C40 / C23), and `stop()` halts
it. Every move is logged in `trajectory` (simulated time, joints, TCP pose) for plots and tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from gripsense.arm import kinematics
from gripsense.arm.errors import ArmError, controller_error_text
from gripsense.arm.interface import Arm
from gripsense.arm.pose import Pose
from gripsense.arm.profile import trapezoid_duration, trapezoid_progress
from gripsense.config.cell import ArmConfig, ToolConfig, WorkspaceConfig

# The controller's orientation speed limit used to time rotations of straight-line moves.
ROTATION_SPEED_RAD_S = np.radians(90.0)
# Straight lines are followed at this spacing (IK at each step); a joint jumping more than
# MAX_JOINT_STEP_RAD between steps means the line passes through a singularity.
PATH_STEP_M = 0.005
PATH_STEP_RAD = np.radians(2.0)
MAX_JOINT_STEP_RAD = np.radians(20.0)


@dataclass(frozen=True)
class TrajectorySample:
    t_s: float
    joints_rad: np.ndarray
    tcp: Pose
    tool: str


class SimulatedLite6(Arm):
    """A Lite 6 in simulated time. `initial_joints_rad` defaults to the cell's initial pose."""

    def __init__(self, arm_config: ArmConfig, tools: dict[str, ToolConfig], workspace: WorkspaceConfig,
                 initial_joints_rad=None):
        super().__init__(arm_config, tools, workspace)
        start = (np.radians(arm_config.initial_joints_deg) if initial_joints_rad is None
                 else np.asarray(initial_joints_rad, dtype=float))
        if kinematics.joint_limit_violations(start):
            raise ArmError(f"simulated arm: initial joints out of limits: {kinematics.joint_limit_violations(start)}")
        self._joints = start
        self._t = 0.0
        self._tcp_between: Pose | None = None  # the commanded TCP between IK checkpoints of a line
        self._vacuum = False
        self.connected = False
        self.trajectory: list[TrajectorySample] = []
        self.commands: list[tuple[str, object]] = []  # what was "sent to the controller", in order
        # Called with every logged sample, so that a simulation of the gripper or the scene can
        # follow the arm on the same clock (e.g. move the emulator's world with the TCP).
        self.observers: list[Callable[[TrajectorySample], None]] = []

    @classmethod
    def from_cell(cls, cell, initial_joints_rad=None) -> "SimulatedLite6":
        return cls(cell.arm, cell.tools, cell.workspace, initial_joints_rad)

    # --- lifecycle ------------------------------------------------------------------------------
    def connect(self) -> None:
        self.connected = True
        self._log()

    def close(self) -> None:
        self.connected = False

    def _require(self):
        if not self.connected:
            raise ArmError("simulated arm: not connected; call connect() first (or use `with arm:`)", code=-1)

    # --- state ----------------------------------------------------------------------------------
    def _apply_tool(self, tool: ToolConfig) -> None:
        self._require()
        self.commands.append(("tool", tool.name))

    def get_joints(self) -> np.ndarray:
        self._require()
        return self._joints.copy()

    def get_pose(self) -> Pose:
        self._require()
        if self._tcp_between is not None:
            return self._tcp_between
        return kinematics.forward_kinematics(self._joints, self.tool.tcp_pose())

    def time_s(self) -> float:
        return self._t

    def sleep(self, seconds: float) -> None:
        self._t += max(0.0, float(seconds))
        self._log()

    def _log(self):
        tcp = (self._tcp_between if self._tcp_between is not None
               else kinematics.forward_kinematics(self._joints, self.tool.tcp_pose()))
        sample = TrajectorySample(self._t, self._joints.copy(), tcp, self.tool.name)
        self.trajectory.append(sample)
        for observer in self.observers:
            observer(sample)

    # --- motion ---------------------------------------------------------------------------------
    def _line(self, target: Pose, speed: float, accel: float):
        """(duration, function t -> TCP pose) of the straight line from here to `target`."""
        start = self.get_pose()
        length, angle = start.distance_to(target)
        rot_accel = ROTATION_SPEED_RAD_S * accel / speed
        lin_t = trapezoid_duration(length, speed, accel)
        rot_t = trapezoid_duration(angle, ROTATION_SPEED_RAD_S, rot_accel)
        # One normalised progress s(t) for both, from whichever motion takes longer, so that
        # position and orientation arrive together as on the controller.
        if lin_t >= rot_t:
            duration, progress = lin_t, (lambda t: trapezoid_progress(t, length, speed, accel) / length)
        else:
            duration, progress = rot_t, (lambda t: trapezoid_progress(t, angle, ROTATION_SPEED_RAD_S, rot_accel) / angle)
        slerp = Slerp([0.0, 1.0], Rotation.concatenate([start.rotation, target.rotation]))

        def at(t: float) -> Pose:
            if duration == 0.0:
                return target
            s = progress(t)
            return Pose(start.position_m + s * (target.position_m - start.position_m), slerp([s])[0])
        steps = max(1, int(np.ceil(max(length / PATH_STEP_M, angle / PATH_STEP_RAD))))
        return duration, at, steps

    def _solve(self, pose: Pose, target: Pose) -> None:
        """IK at a checkpoint of the line: raise the controller's error if the arm cannot follow."""
        try:
            sol = kinematics.inverse_kinematics(pose, self.tool.tcp_pose(), seed_rad=self._joints, extra_seeds=0)
        except kinematics.UnreachableError:
            self.stop()
            raise ArmError(f"simulated arm: stopped at {self.get_pose()!r}: controller error C40 "
                           f"({controller_error_text(40)}) on the way to {target!r}", code=1, controller_error=40) from None
        if np.max(np.abs(sol.joints_rad - self._joints)) > MAX_JOINT_STEP_RAD:
            self.stop()
            raise ArmError(f"simulated arm: stopped at {self.get_pose()!r}: the straight line to {target!r} "
                           "passes through a singularity (a joint would jump); add a waypoint or move in joint space",
                           code=1, controller_error=24)
        self._joints = sol.joints_rad
        self._tcp_between = None

    def _follow(self, duration: float, at: Callable[[float], Pose], times: np.ndarray,
                stop_when: Callable[[], bool] | None = None) -> bool:
        """Move along `at` through `times`. IK runs at checkpoints at most PATH_STEP_M / PATH_STEP_RAD
        apart (and where the move ends or stops); between them the reported TCP pose is the
        commanded one on the line, as the controller reports it, and the joints are the last
        checkpoint's. That keeps fine polling (0.2 mm steps at 1 cm/s) cheap."""
        t0 = self._t
        target = at(duration)
        checkpoint = self.get_pose()
        for i, t in enumerate(times):
            pose = at(t)
            last = i == len(times) - 1
            d_pos, d_rot = checkpoint.distance_to(pose)
            if last or d_pos >= PATH_STEP_M - 1e-12 or d_rot >= PATH_STEP_RAD - 1e-12:
                self._solve(pose, target)
                checkpoint = pose
            else:
                self._tcp_between = pose
            self._t = float(t0 + t)
            self._log()
            if stop_when is not None and stop_when():
                if self._tcp_between is not None:
                    self._solve(pose, target)  # the joints where it stopped
                self.stop()
                return True
        return False

    def _move_linear(self, pose: Pose, speed_m_s: float, accel_m_s2: float, wait: bool) -> None:
        self._require()
        self.commands.append(("move_linear", pose))
        duration, at, steps = self._line(pose, speed_m_s, accel_m_s2)
        # Equal time steps bound the spacing along the path (see _times_for_progress_steps).
        times = _times_for_progress_steps(duration, steps)
        self._follow(duration, at, times)

    def _move_linear_until(self, pose, speed_m_s, accel_m_s2, stop_when, poll_s) -> bool:
        self._require()
        self.commands.append(("move_linear_until", pose))
        duration, at, steps = self._line(pose, speed_m_s, accel_m_s2)
        # Poll on the controller's clock: every poll_s, and at the end of the move.
        times = np.append(np.arange(1, int(np.floor(duration / poll_s)) + 1) * poll_s, duration)
        times = times[np.concatenate([np.diff(times) > 1e-12, [True]])]
        if stop_when():  # the condition may already hold before the arm moves
            return True
        return self._follow(duration, at, times, stop_when)

    def _move_joints(self, joints_rad, speed_rad_s, accel_rad_s2, wait) -> None:
        self._require()
        self.commands.append(("move_joints", joints_rad.copy()))
        self._tcp_between = None
        start = self._joints.copy()
        delta = joints_rad - start
        travel = float(np.max(np.abs(delta)))
        duration = trapezoid_duration(travel, speed_rad_s, accel_rad_s2)
        steps = max(1, int(np.ceil(travel / PATH_STEP_RAD)))
        t0 = self._t
        for t in _times_for_progress_steps(duration, steps):
            s = trapezoid_progress(t, travel, speed_rad_s, accel_rad_s2) / travel if travel > 0 else 1.0
            self._joints = start + s * delta
            self._t = float(t0 + t)
            self._log()
        self._joints = joints_rad.copy()

    # --- end effector and stop ------------------------------------------------------------------
    def set_vacuum(self, on: bool) -> None:
        self._require()
        self.commands.append(("vacuum", bool(on)))
        self._vacuum = bool(on)

    def get_vacuum(self) -> bool:
        return self._vacuum

    def stop(self) -> None:
        self.commands.append(("stop", None))


def _times_for_progress_steps(duration: float, steps: int) -> np.ndarray:
    """Times at which a move of `duration` has covered 1/steps, 2/steps, ... of its path.

    The profile is symmetric and monotonic, so equal time steps suffice for checking and
    logging; the step count only has to bound the spacing along the path.
    """
    if duration <= 0.0:
        return np.array([0.0])
    return np.linspace(0.0, duration, steps + 1)[1:]
