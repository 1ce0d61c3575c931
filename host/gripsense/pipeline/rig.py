"""The hardware of a pick behind one interface: the bench (real arm, camera, board) or the simulation.

The pick pipeline calls the same methods on both. The simulated rig also owns the truth (where
the object really is, what the jaws and the cup really meet) and reports the outcome the paper
counts: placed, dropped, crushed.
"""

from __future__ import annotations

import urllib.parse
from contextlib import ExitStack

import numpy as np

from gripsense.arm import open_arm
from gripsense.arm.pose import Pose
from gripsense.camera.mount import DEFAULT_T_FLANGE_CAMERA
from gripsense.errors import ConfigError
from gripsense.pipeline.clock import SimClock, WallClock
from gripsense.pipeline.scenario import Scenario

HOLDING_STEPS = ("lift", "transfer", "place")


def hand_eye(cell) -> np.ndarray:
    """T_flange_camera from the cell's calibration file, or the nominal mount when there is none."""
    if cell.calibration.hand_eye is None:
        return DEFAULT_T_FLANGE_CAMERA.copy()
    from gripsense.calibration.handeye import load_hand_eye
    return load_hand_eye(cell.calibration.hand_eye)


class BenchRig:
    """The real Lite 6, RealSense and gripper board named in the cell file."""

    simulated = False

    def __init__(self, cell, stack: ExitStack):
        from gripsense.camera import open_cell_camera
        from gripsense.pipeline.preflight import check_bench_gripper
        from gripsense.protocol.board_check import check_board
        from gripsense.protocol.link import GripperLink
        check_bench_gripper(cell)
        self.cell = cell
        self.T_flange_camera = hand_eye(cell)
        self._camera = stack.enter_context(open_cell_camera(cell))   # first: a bad [camera] stops before the arm moves
        self.arm = stack.enter_context(open_arm(cell))      # connects; stops the arm on the way out
        self.link = stack.enter_context(GripperLink.open(cell.gripper.port, heartbeat_s=0.5))
        # A board on defaults grips with the default FSR tables: logged loudly before the arm moves.
        self.board_status = check_board(self.link)
        self.clock = WallClock()
        self.session = None

    def camera(self, T_base_camera):
        return self._camera

    def prepare_grasp(self, tool: str, grasp: Pose) -> str | None:
        return None

    def before_step(self, step, holding: bool) -> None:
        pass

    def after_step(self, step) -> None:
        pass

    def seal_poll(self) -> None:
        pass

    def before_release(self) -> None:
        pass

    def outcome(self) -> dict:
        return {}


class SimRig:
    """The simulated Lite 6, the synthetic camera and the firmware (emulator, AVR image in simavr, native C core)."""

    simulated = True

    def __init__(self, cell, scenario: Scenario, stack: ExitStack, firmware: str = "emulator"):
        from gripsense.arm.sim import SimulatedLite6
        from gripsense.camera.synthetic import Placement
        if scenario.drawn is not None or not scenario.upright:
            raise ConfigError(f"{scenario.object} ({scenario.rest}): the vertical physics has the catalogue's "
                              "upright objects only; use --physics mujoco")
        self.cell, self.scenario = cell, scenario
        self.spec = scenario.spec
        self.placement = Placement(self.spec, scenario.x_m, scenario.y_m, scenario.yaw_rad)
        self.T_flange_camera = hand_eye(cell)
        self.arm = stack.enter_context(SimulatedLite6.from_cell(cell))
        self.board, self.link = open_sim_board(firmware, scenario, stack)
        self.clock = SimClock(self.arm, self.board, self.link)
        self.world = None
        self.contact = None
        self.tool = None
        self._at_release = None
        self.session = None

    def camera(self, T_base_camera):
        from gripsense.camera.synthetic import SyntheticCamera
        return SyntheticCamera(self.placement, T_base_camera, seed=self.scenario.seed)

    def prepare_grasp(self, tool: str, grasp: Pose) -> str | None:
        """Put the truth of this grasp into the physics; returns why the jaws will miss, if they will."""
        from gripsense.pipeline import sim_world
        self.tool = tool
        if tool == "vacuum":
            self.world = sim_world.World(self.spec, mu=self.scenario.mu, mass_kg=self.scenario.mass_kg,
                                         seed=self.scenario.seed, present=False)
            self.board.set_world(self.world)
            return None
        self.contact = sim_world.jaw_contact(self.spec, self.placement, grasp)
        self.world = sim_world.jaw_world(self.spec, self.contact, self.scenario.mass_kg, self.scenario.mu,
                                         self.scenario.seed)
        self.board.set_world(self.world)
        return None if self.contact.present else self.contact.reason

    def before_step(self, step, holding: bool) -> None:
        """While the object is held, the physics follows the arm's vertical motion."""
        if self.world is None or not holding:
            return
        start = self.arm.get_pose().position_m
        delta = step.pose.position_m - start
        dist = float(np.linalg.norm(delta))
        if dist < 1e-6:
            return
        share = abs(delta[2]) / dist        # the vertical part of the straight line's speed and acceleration
        if share < 1e-6:
            return
        # This physics follows one trapezoid per step: a two-speed step (motion.planner.step_moves)
        # is followed at its fast speed throughout, the harsher of its two for the held object.
        speed = step.speed_m_s if step.fast_speed_m_s is None else step.fast_speed_m_s
        self.world.move_gripper(float(delta[2]), speed_m_s=speed * share,
                                accel_m_s2=self.cell.arm.accel_m_s2 * share)

    def after_step(self, step) -> None:
        self.seal_poll()

    def seal_poll(self) -> None:
        """Advance the board to the arm's time, with the cup's true contact."""
        if self.world is not None and self.tool == "vacuum":
            from gripsense.pipeline.sim_world import cup_contact
            touching, on_face = cup_contact(self.spec, self.placement, self.arm.get_pose())
            attached = self.world.vacuum_pa <= self.cell.vacuum.seal_kpa * 1000 and self.world.vacuum_on
            self.world.set_vacuum(self.arm.get_vacuum(), cup_on_face=on_face or (attached and self.world.cup_on_face))
        self.clock.sync()

    def before_release(self) -> None:
        """What the object did while carried: the release itself sets it down from a few mm."""
        self.clock.sync()
        if self.world is not None:
            self._at_release = self.world.state()

    def outcome(self) -> dict:
        if self.world is None:
            return {}
        s = self._at_release or self.world.state()
        out = {"dropped": bool(s.dropped), "crushed": bool(s.crushed), "lifted": bool(s.lifted),
               "slide_m": round(float(s.slide_m), 5), "peak_normal_force_n": round(float(s.peak_normal_force_n), 3),
               "object_z_m": round(float(s.object_z_m), 5), "vacuum_pa": round(float(s.vacuum_pa), 1)}
        if self.contact is not None:
            out["jaw_contact"] = self.contact.to_dict()
        return out


class EmulatorBoard:
    """The in-process emulator behind an emu:// port: advance its stepped clock, swap its physics."""

    def __init__(self, port):
        self.port = port

    def advance(self, seconds: float) -> None:
        self.port.advance(seconds)

    def set_world(self, world) -> None:
        self.port.board.world = world


# The emulator's own object for a family trial: its physics is replaced by the MuJoCo world's
# (world.board_loop.attach) before the board runs, so this name only starts it.
FAMILY_STAND_IN = "box"


def emulator_url(scenario: Scenario) -> str:
    name = FAMILY_STAND_IN if scenario.drawn is not None else scenario.object
    query = urllib.parse.urlencode({"object": name, "seed": scenario.seed, "mu": f"{scenario.mu:.4f}",
                                    "mass": f"{scenario.mass_kg:.4f}", "autolift": 0})
    return f"emu://?{query}"


FIRMWARES = ("emulator", "simavr", "native")    # the simulated boards open_sim_board opens


def check_firmware(firmware: str) -> str:
    """The simulated firmware's name, or a one-line error naming the choices."""
    if firmware not in FIRMWARES:
        raise ConfigError(f"--firmware {firmware!r} is unknown: use emulator, simavr or native")
    return firmware


def open_sim_board(firmware: str, scenario: Scenario, stack: ExitStack, source=None):
    """(board, link) for the simulated firmware: "emulator" (Python), "simavr" (the real AVR image)
    or "native" (the portable C core compiled for the host).

    `source` (simavr, native): what the board's pins are wired to (`simavr_board.AdcSource`); by
    default the vertical physics. The Python board's physics is swapped after it opens."""
    from gripsense.protocol.link import GripperLink
    check_firmware(firmware)
    if firmware == "emulator":
        link = stack.enter_context(GripperLink.open(emulator_url(scenario)))
        return EmulatorBoard(link.port), link
    if firmware == "simavr":
        from gripsense.pipeline.simavr_board import open_simavr_board
        return open_simavr_board(scenario, stack, source)
    from gripsense.pipeline.native_board import open_native_board
    return open_native_board(scenario, stack, source)
