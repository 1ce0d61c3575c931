"""The board in the loop on the MuJoCo world: the Python reference board (EmulatedBoard) reads the world's ADC counts and drives its servo, 1 ms at a time; a grip-lift-hold trial.

What the firmware sees is unchanged: the board is `emulator.board.EmulatedBoard`, the very
object behind emu:// and `gripsense pick --sim`, with its protocol layer and `slip.grip.GripCore`
inside. Only its physics is swapped, the way `pipeline.rig.EmulatorBoard.set_world` swaps it:

- `WorldPhysics` stands where `emulator.physics.World` stood: `step(pulse_us, dt)` steps the
  MuJoCo `World` by one millisecond with the board's current servo pulse;
- `WorldCounts` stands where the board's own `SensorChain` stood: it hands the board the eight
  FSR counts and the pressure count the MuJoCo world's sensor chain produced that millisecond
  (one sensor chain, the world's, so its seeded gains and noise are the ones in the verdict's
  trace).

The host side of `grip_and_lift` speaks to the board in protocol frames (`encode_frame` into
`receive`, the board's output through a `FrameDecoder`) with the commands the pipeline sends
(`pipeline.gripper.GripperSession`, `pipeline.pick._execute`): the force limit, the contact
threshold, `max_compensations = 0` for the ablation, `grip_close` until the board reports
contact and 0.3 s to settle, `grip_lift` as the arm starts the slow lift, a hold, `grip_open`,
with a heartbeat at least every 250 ms as `pipeline.clock.SimClock` sends them. The world judges
the object before the release (as `pipeline.rig.SimRig.before_release` does).

The AVR image in simavr runs on the same world through `WorldAdc`, the `AdcSource` that
`pipeline.simavr_board.SimavrPort` steps each millisecond (the pulse measured on D11 into
`World.step`, the world's nine counts into the simulated ADC). `grip_on_link` runs one short
grip-lift-hold through the pipeline's own link, session and clock on either board, to compare them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.config.cell import load_cell
from gripsense.emulator.actuator import SERVO_FRAME_S
from gripsense.emulator.board import DT_S, BoardOptions, EmulatedBoard
from gripsense.emulator.physics import GRASP_HEIGHT_M
from gripsense.errors import InputError
from gripsense.objects import OBJECTS, ObjectSpec, get_object
from gripsense.protocol import generated as g
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame
from gripsense.slip.analyze import Trace
from gripsense.slip.record import phase_name
from gripsense.world.world import Sensors, Verdict, World, with_physics

# The cell file's values (host/gripsense/data/cell.example.toml), which the pipeline sends or uses.
CONTACT_THRESHOLD_N = 0.4          # [thresholds] contact_threshold_n (paper: 0.4 N)
MAX_GRIP_FORCE_N = 20.0            # [gripper] max_grip_force_n, summed over the eight FSRs
OPEN_CONTAINER_MAX_FORCE_N = 4.5   # [gripper] open_container_max_force_n (cups)
LIFT_SPEED_M_S = 0.02              # [motion] slow_speed_m_s: the lift
ACCEL_M_S2 = 0.50                  # [arm] accel_m_s2
TELEMETRY_HZ = 200                 # GripperSession's telemetry rate
SETTLE_S = 0.3                     # GripperSession.close_until_contact: settle after contact
CONTACT_TIMEOUT_S = 4.0            # ... and how long it waits for contact
RELEASE_TIMEOUT_S = 3.0            # GripperSession.release
HEARTBEAT_S = 0.25                 # pipeline.clock.HEARTBEAT_MS
OFFSET_U_M = 0.003                 # emulator.physics.World: the object off the pads' centre, uniform +-3 mm
OPEN_CONTAINER_SHAPES = ("frustum",)   # the pipeline tells an open container from the cloud; here the shape says it


class WorldPhysics:
    """The MuJoCo `World` behind the interface EmulatedBoard expects of `emulator.physics.World`."""

    def __init__(self, world: World):
        self.world = world
        self.last: Sensors | None = None
        self.true_forces_n: list[tuple[float, ...]] = []     # per step: the true force on each FSR
        self.jaw_normal_n: list[tuple[float, float]] = []     # per step: each pad's normal force on the object
        self.pulses_us: list[int | None] = []                 # per step: the servo pulse the board drove
        self.fsr_counts: list[tuple[int, ...]] = []           # per step: the eight FSR counts the board read

    def step(self, pulse_us: int | None, dt: float = DT_S) -> list[float]:
        """One millisecond with the board's servo pulse; the eight true FSR forces (N)."""
        if abs(dt - self.world.model.opt.timestep) > 1e-12:
            raise InputError(f"board step {dt} s: the MuJoCo world steps {self.world.model.opt.timestep} s only")
        self.last = self.world.step(pulse_us)
        self.pulses_us.append(pulse_us)
        self.fsr_counts.append(self.last.fsr_counts)
        self.true_forces_n.append(self.last.fsr_forces_n)
        self.jaw_normal_n.append(self.world.jaw_normal_n)
        return list(self.last.fsr_forces_n)

    @property
    def vacuum_pa(self) -> float:
        return self.last.pressure_pa if self.last is not None else 0.0

    def start_lift(self, height_m: float = 0.10, speed_m_s: float = LIFT_SPEED_M_S,
                   accel_m_s2: float = ACCEL_M_S2) -> None:
        """The arm lifts the tool (what the emulator's autolift calls on grip_lift)."""
        self.world.lift(height_m, speed_m_s, accel_m_s2)


class WorldCounts:
    """In place of the board's SensorChain: the ADC counts the world's own sensor chain produced this step."""

    def __init__(self, physics: WorldPhysics):
        self.physics = physics

    def sample(self, forces_n, pressure_pa: float, dt_s: float) -> list[int]:
        s = self.physics.last
        if s is None:
            raise InputError("the board sampled before the world stepped: step WorldPhysics first")
        return list(s.fsr_counts) + [s.pressure_counts]


class WorldAdc:
    """The MuJoCo world wired to the AVR image's pins (`pipeline.simavr_board.AdcSource`): one
    millisecond of the world with the servo pulse simavr measured on D11, and the nine ADC counts
    the world's sensor chain produced, the very counts `WorldCounts` hands the Python board.

    The pulses simavr reports are the AVR's Timer1 frames, each as it ends on the pin, so the
    world's servo takes each one at once (`ServoDrive.framed = False`) instead of latching it at
    a 20 ms frame phase of its own, which stands for that timer in the Python board's loop.
    `framed=True` for a board that gives the width it outputs now (the native core's HAL), whose
    frames are then the world servo's, as for the Python board."""

    def __init__(self, world: World, framed: bool = False):
        self.physics = WorldPhysics(world)
        world.servo.framed = framed

    @classmethod
    def for_board(cls, world: World, firmware: str) -> "WorldAdc":
        """The pins of `firmware` ("simavr": pulses measured frame by frame on the pin; "native":
        the width its HAL drives now, framed by the world's servo) on `world`."""
        return cls(world, framed=firmware == "native")

    @property
    def world(self) -> World:
        return self.physics.world

    def step(self, pulse_us: int | None) -> list[int]:
        self.physics.step(pulse_us, DT_S)
        s = self.physics.last
        return list(s.fsr_counts) + [s.pressure_counts]


def attach(board: EmulatedBoard, world: World) -> WorldPhysics:
    """Wire a board to a MuJoCo world (its physics and its ADC inputs); returns the physics adapter."""
    physics = WorldPhysics(world)
    board.world = physics
    board.sensors = WorldCounts(physics)
    return physics


class _Host:
    """The host end of the wire, in-process and stepped: request frames in, replies and events out."""

    def __init__(self, board: EmulatedBoard):
        self.board = board
        self.decoder = FrameDecoder()
        self.seq = 0
        self.events: list[dict] = []
        self.telemetry = 0
        self._last_frame_ms = board.t

    def request(self, name: str, **fields) -> dict:
        self.seq = (self.seq + 1) & 0xFF
        self.board.receive(encode_frame(name, fields, self.seq))
        self._last_frame_ms = self.board.t
        reply = None
        for msg in self._drain():
            if msg.is_reply and msg.name != "log":
                reply = msg
        if reply is None or reply.name == "nak":
            detail = "" if reply is None else f" (nak {g.Status(reply['status']).name.lower()})"
            raise InputError(f"the board refused {name} {fields}{detail}")
        return reply.fields

    def config_set(self, name: str, value: int) -> None:
        self.request("config_set", param=g.CONFIG_PARAMS[name].id, value=int(value))

    def _drain(self):
        out = []
        for item in self.decoder.feed(self.board.read_output()):
            if not isinstance(item, DecodedFrame):
                raise InputError(f"the board sent a bad frame: {item}")
            msg = item.message
            if msg.name == "event":
                f = msg.fields
                self.events.append({"t_s": f["time_ms"] / 1000.0, "kind": g.EventKind(f["kind"]).name.lower(),
                                    "detail": int(f["detail"]), "value": int(f["value"])})
            elif msg.name == "telemetry":
                self.telemetry += 1
            out.append(msg)
        return out

    def step(self) -> None:
        """One board millisecond; a heartbeat when the host has been quiet for 250 ms (SimClock)."""
        self.board.step(1)
        if self.board.t - self._last_frame_ms >= HEARTBEAT_S * 1000:
            self.request("heartbeat")
        else:
            self._drain()

    def kinds(self, since: int = 0) -> list[str]:
        return [e["kind"] for e in self.events[since:]]


@dataclass
class TrialResult:
    """One grip-lift-hold trial: what the board reported, what the world did, and the verdict."""

    object: str
    seed: int
    mass_kg: float
    mu: float
    compensate: bool
    t_s: np.ndarray                 # (n,) firmware time of each sample
    forces_n: np.ndarray            # (n, 8) the forces the board computed from its ADC counts
    counts: np.ndarray              # (n, 8) the FSR counts it read
    true_forces_n: np.ndarray       # (n, 8) the world's true force on each FSR
    jaw_normal_n: np.ndarray        # (n, 2) each pad's true normal force on the object
    object_z_m: np.ndarray          # (n,) the height of the object's base centre (its local origin)
    tcp_z_m: np.ndarray             # (n,) the height of the tool's TCP (the carriage, where it is)
    servo_cdeg: np.ndarray          # (n,) the servo angle the board commands (-1: not driven)
    state: list[str]                # the board's grip state per sample (open, closing, hold, compensating, ...)
    phase: list[str]                # the host's stage per sample: close, settle, lift, hold, release
    events: list[dict]              # every event frame the board sent (t_s, kind, detail, value)
    verdict: Verdict                # the world's judgement before the release
    contact_t_s: float | None
    lift_t_s: float | None
    rise_m: float                   # how far the object rose by the end of the hold
    max_grip_force_mn: int
    lift_m: float = 0.10
    telemetry_frames: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """The trial succeeded: contact, the object lifted with the tool, nothing the world objects to."""
        return self.verdict.ok and self.verdict.lifted

    @property
    def reason(self) -> str:
        """Why not (the world's reasons first; then, as pipeline.pick does, a grip that never lifted it)."""
        if self.contact_t_s is None:
            return "; ".join(self.notes) or "no contact"
        if not self.verdict.ok:
            return self.verdict.reason
        return "ok" if self.verdict.lifted else "never left the table: the pads slid up it"

    def times(self, kind: str) -> list[float]:
        """Firmware times (s) of the events of one kind (slip_detected, compensation_applied, ...)."""
        return [e["t_s"] for e in self.events if e["kind"] == kind]

    @property
    def slips(self) -> list[float]:
        return self.times("slip_detected")

    @property
    def compensations(self) -> list[float]:
        return self.times("compensation_applied")

    def trace(self) -> Trace:
        """The board's force trace in the format `gripsense slip analyze` reads (phase "lift" at the lift)."""
        phase = list(self.state)
        if self.lift_t_s is not None:
            k = int(np.searchsorted(self.t_s, self.lift_t_s))
            if k < len(phase):
                phase[k] = "lift"
        return Trace(self.t_s.tolist(), self.forces_n.tolist(), phase)


# Heights this world grips at where the emulator's would not work here. The paper cup at the
# emulator's 62 mm: the flat finger above each pad (2 mm behind the pad's face) meets the cup's
# rolled lip (2.5 mm proud of the rim, and the wall flares 1.2 mm from the pad's top to the lip)
# while the pad is still ~1 mm off the wall, so the FSRs never see the cup and the board closes
# to its limit on the lip (5.9 N: crushed). At 73 mm the pads' top 22 mm cover the lip and the
# wall below it, and the sensors see the grip (README, findings). The emulator's 1-D physics has
# no lip and keeps its 62 mm.
WORLD_GRASP_HEIGHT_M = {"paper_cup": 0.073}


def grasp_height_m(spec: ObjectSpec) -> float:
    """Where the pads' centre grips the object above the table: the emulator's per-object heights
    (WORLD_GRASP_HEIGHT_M where this world's geometry needs another)."""
    if spec.name in WORLD_GRASP_HEIGHT_M:
        return WORLD_GRASP_HEIGHT_M[spec.name]
    if spec.name in GRASP_HEIGHT_M:
        return GRASP_HEIGHT_M[spec.name]
    return spec.top_height_m / 2.0


def grip_and_lift(spec, seed: int = 0, *, compensate: bool = True, lift_m: float = 0.10, hold_s: float = 2.0,
                  mu: float | None = None, mass_kg: float | None = None, release: bool = True,
                  contact_threshold_n: float = CONTACT_THRESHOLD_N, max_grip_force_n: float | None = None,
                  offset_u_m: float | None = None, config: dict | None = None, arm: bool = False) -> TrialResult:
    """Close on `spec` (a catalogue name or ObjectSpec, upright at the origin), lift it `lift_m`, hold `hold_s`, release.

    `arm=True`: the Lite 6 carries the tool (`World(..., arm=True)`, the example cell) and the
    object stands at the centre of the cell's pick area instead of the origin (inside the arm's base).

    The board runs the firmware's defaults (0.4 N contact, 30 deg/s closing, 5 deg steps) unless
    `config` names other parameters; `compensate=False` is the experiment's ablation
    (max_compensations = 0). `mu` / `mass_kg` replace the catalogue's friction and mass for
    this trial. The world's verdict is taken at the end of the hold, before the release.
    """
    spec = get_object(spec) if isinstance(spec, str) else spec
    if not isinstance(spec, ObjectSpec):
        raise InputError(f"grip_and_lift object {spec!r}: give a catalogue name or an ObjectSpec")
    if not (isinstance(lift_m, (int, float)) and math.isfinite(lift_m) and 0.0 < lift_m <= 0.4):
        raise InputError(f"grip_and_lift lift_m={lift_m!r}: give a lift in (0, 0.4] m (the cell's lift_height_m range)")
    if not (isinstance(hold_s, (int, float)) and math.isfinite(hold_s) and 0.0 <= hold_s <= 600.0):
        raise InputError(f"grip_and_lift hold_s={hold_s!r}: give a hold in [0, 600] s")
    changes = {}
    if mu is not None:
        if not (math.isfinite(mu) and 0.0 < mu <= 2.0):
            raise InputError(f"grip_and_lift mu={mu!r}: give a friction coefficient in (0, 2]")
        changes["friction_mu"] = float(mu)
    if mass_kg is not None:
        if not (math.isfinite(mass_kg) and mass_kg > 0.0):
            raise InputError(f"grip_and_lift mass_kg={mass_kg!r}: give a mass > 0 kg")
        changes["mass_kg"] = float(mass_kg)
    if changes:
        spec = with_physics(spec, **changes)
    if max_grip_force_n is None:
        max_grip_force_n = OPEN_CONTAINER_MAX_FORCE_N if spec.shape in OPEN_CONTAINER_SHAPES else MAX_GRIP_FORCE_N

    if offset_u_m is None:
        # where along the pads' width the object sits: the grasp's position error, seeded (the
        # emulator's physics draws the same +-3 mm). Centred exactly, an upright cylinder loads
        # both sensor columns alike and the eight forces have no pattern but the FSR gains.
        offset_u_m = float(np.random.default_rng([seed, 12]).uniform(-OFFSET_U_M, OFFSET_U_M))
    if not (math.isfinite(offset_u_m) and abs(offset_u_m) <= 0.015):
        raise InputError(f"grip_and_lift offset_u_m={offset_u_m!r}: give a finite offset within the pads' +-15 mm")
    # the jaws close along base y (down_rotation), so the pads' width axis is base x
    if arm:
        cx, cy, _ = load_cell(None).pick_area.centre_m
        world = World(Placement(spec, float(cx), float(cy)), tcp_pos=(cx + offset_u_m, cy, grasp_height_m(spec)),
                      seed=seed, arm=True)
    else:
        world = World(spec, tcp_pos=(offset_u_m, 0.0, grasp_height_m(spec)), seed=seed)
    board = EmulatedBoard(BoardOptions(object=spec.name if spec.name in OBJECTS else "bottle", seed=seed,
                                       autolift=False))
    physics = attach(board, world)
    host = _Host(board)
    host.request("identify_request", schema_hash=g.SCHEMA_HASH)
    host.config_set("telemetry_rate_hz", TELEMETRY_HZ)
    limit_mn = int(round(max_grip_force_n * 1000))
    host.config_set("max_grip_force_mn", limit_mn)
    host.config_set("contact_threshold_mn", int(round(contact_threshold_n * 1000)))
    if not compensate:
        host.config_set("max_compensations", 0)       # GripperSession.disable_compensation
    for name, value in (config or {}).items():
        if name not in g.CONFIG_PARAMS:
            raise InputError(f"grip_and_lift config {name!r}: not a board parameter ({', '.join(g.CONFIG_PARAMS)})")
        host.config_set(name, value)

    t, state, phase, z, tcp_z, servo = [], [], [], [], [], []
    forces, counts = [], []

    def run(stage: str, samples: int, until=None) -> bool:
        for _ in range(samples):
            host.step()
            r = board.trace[-1]
            t.append(r.t / 1000.0)
            forces.append(r.forces_mn)
            counts.append(r.adc[:8])
            state.append(phase_name(board.core.state))
            phase.append(stage)
            z.append(float(world.object_pose()[2, 3]))
            tcp_z.append(float(world.gripper_pose()[2, 3]))
            servo.append(-1 if r.servo_cdeg is None else r.servo_cdeg)
            if until is not None and until():
                return True
        return until is None

    board.trace = []
    notes = []
    z0 = float(world.object_pose()[2, 3])
    seen = len(host.events)
    host.request("grip_close")
    contact = run("close", int(CONTACT_TIMEOUT_S * 1000),
                  lambda: "contact" in host.kinds(seen) or ("limit_reached" in host.kinds(seen)
                                                           and board.core.state == g.GripState.OPEN))
    contact_t = next((e["t_s"] for e in host.events[seen:] if e["kind"] == "contact"), None)
    lift_t = None
    if contact_t is None:
        notes.append("no contact: the jaws closed to their limit" if contact else
                     f"neither contact nor a limit within {CONTACT_TIMEOUT_S:g} s of grip_close")
    else:
        run("settle", int(SETTLE_S * 1000))
        host.request("grip_lift")                     # the pipeline notifies the lift as the arm starts it
        lift_t = board.t / 1000.0
        physics.start_lift(lift_m)
        run("lift", 60_000, lambda: not world.moving)
        run("hold", int(round(hold_s * 1000)))
    verdict = world.judge()
    rise = float(world.object_pose()[2, 3]) - z0
    if release:
        host.request("grip_open")
        run("release", int(RELEASE_TIMEOUT_S * 1000), lambda: board.core.state == g.GripState.OPEN)
    n = len(t)
    return TrialResult(
        object=spec.name, seed=seed, mass_kg=spec.mass_kg, mu=spec.friction_mu, compensate=compensate,
        t_s=np.asarray(t), forces_n=np.asarray(forces, float).reshape(n, 8) / 1000.0,
        counts=np.asarray(counts, int).reshape(n, 8),
        true_forces_n=np.asarray(physics.true_forces_n, float).reshape(n, 8),
        jaw_normal_n=np.asarray(physics.jaw_normal_n, float).reshape(n, 2),
        object_z_m=np.asarray(z), tcp_z_m=np.asarray(tcp_z), servo_cdeg=np.asarray(servo, int), state=state, phase=phase, events=list(host.events), verdict=verdict,
        contact_t_s=contact_t, lift_t_s=lift_t, rise_m=rise, max_grip_force_mn=limit_mn,
        telemetry_frames=host.telemetry, notes=notes, lift_m=lift_m)



@dataclass
class LinkTrial:
    """One grip-lift-hold on the MuJoCo world through the pipeline's own link and session."""

    firmware: str
    events: list[dict]              # GripperSession.events (t_s: firmware seconds since the session's first frame)
    samples: list                   # GripperSession.samples: (t_s, TelemetrySample), at telemetry_hz
    close_t_s: float | None         # session time of the first telemetry sample in state "closing"
    pulses_us: list                 # per world step: the servo pulse the board drove (None: no pulse yet)
    true_forces_n: np.ndarray       # (n, 8) per world step: the world's true force on each FSR
    fsr_counts: np.ndarray          # (n, 8) per world step: the FSR counts the board read
    gap_open_m: float               # the jaws' gap before grip_close and after the hold
    gap_held_m: float
    verdict: Verdict
    contact: bool
    servo_frame_phase_s: float      # when in each 20 ms the world's servo takes a new pulse (world time)
    close_world_s: float            # the world's time when grip_close was sent

    def times(self, kind: str) -> list[float]:
        return [e["t_s"] for e in self.events if e["kind"] == kind]

    def since_close(self, kind: str) -> list[float]:
        """Event times (s) after the board began closing (the first telemetry frame in "closing")."""
        return [t - self.close_t_s for t in self.times(kind)]

    def grip_n(self, state: str = "hold") -> list[float]:
        """The board's summed FSR force (N) in each telemetry sample taken in `state` (slip analyze's names)."""
        return [sum(smp.forces_n) for (t, smp), name in zip(self.samples, self.state_names) if name == state]

    def compensations(self) -> list[float]:
        return self.times("compensation_applied")

    def states(self) -> list[tuple[float, str]]:
        """(time since closing began, grip state) at each change of state in the telemetry."""
        out = []
        for (t, sample), name in zip(self.samples, self.state_names):
            if not out or out[-1][1] != name:
                out.append((t - self.close_t_s, name))
        return out

    state_names: list = field(default_factory=list)


def grip_on_link(spec, seed: int = 0, firmware: str = "emulator", *, lift_m: float = 0.02, hold_s: float = 0.3,
                 telemetry_hz: int = 1000, contact_threshold_n: float = CONTACT_THRESHOLD_N,
                 max_grip_force_n: float = MAX_GRIP_FORCE_N, offset_u_m: float = 0.0, start_s: float = 0.1,
                 servo_frame_phase_s: float | None = None) -> LinkTrial:
    """Close on `spec` (upright at the origin, the tool on its mocap carriage), lift `lift_m`, hold, release,
    on either board, through what the pick uses: `GripperLink`, `pipeline.gripper.GripperSession`
    and `pipeline.clock.SimClock` (the simulated arm's clock, standing still, as its time source).

    firmware "emulator": the Python board behind emu:// with `attach`; "simavr": the AVR image,
    its pins wired to the world by `WorldAdc` (`pipeline.simavr_board.SimavrPort`). Either way the
    world steps once per board millisecond with the board's servo pulse, and the board reads the
    world's counts. A short scene (lift 2 cm, hold 0.3 s), for comparing the boards.

    `grip_close` is sent once the world has run `start_s`. The servo's 20 ms frames: the AVR's are
    its Timer1's (`LinkTrial.servo_frame_phase_s` gives their phase in world time, when the world
    first takes a pulse); the Python board's are the world servo's, drawn from `seed`, or put at
    `servo_frame_phase_s` (mod 20 ms) to run in phase with another trial's."""
    from contextlib import ExitStack

    from gripsense.arm.sim import SimulatedLite6
    from gripsense.pipeline.clock import SimClock
    from gripsense.pipeline.gripper import GripperSession
    from gripsense.protocol.link import GripperLink

    from gripsense.pipeline.rig import check_firmware
    check_firmware(firmware)
    spec = get_object(spec) if isinstance(spec, str) else spec
    world = World(spec, tcp_pos=(offset_u_m, 0.0, grasp_height_m(spec)), seed=seed)
    with ExitStack() as stack:
        if firmware in ("simavr", "native"):
            if firmware == "simavr":
                from gripsense.pipeline.simavr_board import open_simavr_link as open_link
            else:
                from gripsense.pipeline.native_board import open_native_link as open_link
            source = WorldAdc.for_board(world, firmware)
            board, link = open_link(source, stack)
            physics = source.physics
        else:
            from gripsense.pipeline.rig import EmulatorBoard
            link = stack.enter_context(GripperLink.open(f"emu://?object=bottle&seed={seed}&autolift=0"))
            board = EmulatorBoard(link.port)
            physics = attach(link.port.board, world)
        arm = stack.enter_context(SimulatedLite6.from_cell(load_cell(None)))
        clock = SimClock(arm, board, link)
        session = GripperSession(link, clock, telemetry_hz=telemetry_hz)
        stack.callback(session.close)
        link.config_set("max_grip_force_mn", int(round(max_grip_force_n * 1000)))
        link.config_set("contact_threshold_mn", int(round(contact_threshold_n * 1000)))
        clock.catch_up()                    # the AVR's boot and replies ran its world ahead of the arm's clock
        clock.wait(max(0.0, start_s - world.t_s))
        phase = world.servo.frame_phase_s % SERVO_FRAME_S
        if firmware == "emulator":
            if servo_frame_phase_s is not None:
                phase = servo_frame_phase_s % SERVO_FRAME_S
                t = world.servo.t_s
                world.servo.frame_phase_s = t + (phase - t) % SERVO_FRAME_S
        gap_open = world.jaw_gap_m()
        close_world_s = world.t_s
        contact = session.close_until_contact(timeout_s=CONTACT_TIMEOUT_S, settle_s=SETTLE_S)
        if contact:
            session.notify_lift()
            world.lift(lift_m, LIFT_SPEED_M_S, ACCEL_M_S2)
            while world.moving:
                clock.wait(0.01)
            clock.wait(hold_s)
        gap_held = world.jaw_gap_m()
        verdict = world.judge()
        session.release(timeout_s=RELEASE_TIMEOUT_S)
        clock.sync()
        if firmware == "simavr" and board.sim.pulses:
            # the AVR's Timer1 frames (it drives no pulse before the first grip command): the world
            # takes a pulse at the first whole millisecond after it ended, plus one
            first = board.sim.pulses[0]
            phase = ((int(first.rise_us + first.width_us) // 1000 + 2) / 1000.0) % SERVO_FRAME_S
        with session._lock:
            samples = list(session.samples)
            names = list(session._phases)
            events = list(session.events)
    close_t = next((t for (t, smp), name in zip(samples, names) if name == "closing"), None)
    n = len(physics.true_forces_n)
    return LinkTrial(firmware=firmware, events=events, samples=samples, close_t_s=close_t,
                     pulses_us=list(physics.pulses_us), true_forces_n=np.asarray(physics.true_forces_n).reshape(n, 8),
                     fsr_counts=np.asarray(physics.fsr_counts, int).reshape(n, 8),
                     gap_open_m=gap_open, gap_held_m=gap_held, verdict=verdict, contact=contact,
                     servo_frame_phase_s=phase, close_world_s=close_world_s, state_names=names)
