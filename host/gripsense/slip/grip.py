"""The firmware's grip state machine (firmware/BEHAVIOUR.md sections 4-7): the reference the C core mirrors.

`GripCore` is the whole firmware minus the wire: commands in (already decoded), one ADC sample per
`step()`, events, telemetry and the commanded servo angle out. It is deterministic and does no
I/O; the emulator wraps it with the protocol (seq, replies, retransmission, schema check) and
the physics, and the scenario vectors record exactly its inputs and outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from gripsense.protocol import generated as g
from gripsense.slip.calibration import FsrCalibration, table_problem
from gripsense.slip.detector import SlipDetector

GripState, EventKind, Limit, Status = g.GripState, g.EventKind, g.Limit, g.Status

SAMPLE_RATE_HZ = 1000          # one sample per ms: every *_ms parameter is a count of samples
ADC_CHANNELS = 9               # A0-A7 the FSRs, A8 the vacuum pressure sensor
ADC_FULL_SCALE = 1023          # an FSR reading this is saturated (FaultCode.sensor_saturated)
COMPENSATION_RAMP_CDEG = 10    # per sample = 100 deg/s: a 5 deg step spans 2.5 servo frames, so the force limit can act
SERVO_FRAME_SAMPLES = 20       # the servo takes a new pulse width every 20 ms (50 Hz)
# On the force limit the ramp steps back by what it added during the last servo frame: the servo
# has not executed that yet, and the force measured now is that of the angle one frame ago.
FORCE_LIMIT_BACKOFF_CDEG = SERVO_FRAME_SAMPLES * COMPENSATION_RAMP_CDEG
OPENING_RAMP_CDEG = 30         # per sample = 30,000 cdeg/s while opening
SERVO_PULSE_MIN_US, SERVO_PULSE_MAX_US = 500, 2500
CDEG_PER_US = 9                # 500 us = 0 deg, 2500 us = 180 deg
PRESSURE_MV_MIN, PRESSURE_MV_MAX = 400, 4600   # XGZP6847A outputs 0.5-4.5 V; 0.1 V slack
INT32_MAX = (1 << 31) - 1

DEFAULT_CONFIG = {name: spec.default for name, spec in g.CONFIG_PARAMS.items()}
PARAM_NAMES = {spec.id: name for name, spec in g.CONFIG_PARAMS.items()}


def config_problem(name: str, value: int) -> str | None:
    """None if `value` is allowed for parameter `name`, else why not."""
    spec = g.CONFIG_PARAMS[name]
    if not spec.min <= value <= spec.max:
        return f"{name} must lie in [{spec.min}, {spec.max}], got {value}"
    if name == "telemetry_rate_hz" and value and SAMPLE_RATE_HZ % value:
        return f"telemetry_rate_hz must divide {SAMPLE_RATE_HZ} (or be 0), got {value}"
    return None


ConfigConflict = g.ConfigConflict
# The cross-parameter rules (BEHAVIOUR.md section 7): what each one says, and the fix.
CONFLICT_TEXT = {
    ConfigConflict.OPEN_NOT_BELOW_MAX: ("open_angle_cdeg must be below max_servo_angle_cdeg",
                                        "lower open_angle_cdeg or raise max_servo_angle_cdeg first"),
    ConfigConflict.CONTACT_NOT_BELOW_FORCE_LIMIT: ("contact_threshold_mn must be below max_grip_force_mn",
                                                   "lower contact_threshold_mn or raise max_grip_force_mn first"),
    ConfigConflict.SEAL_RELEASE_NOT_BELOW_ZERO: ("vacuum_seal_threshold_pa + vacuum_hysteresis_pa must be below 0 Pa",
                                                 "lower vacuum_seal_threshold_pa or vacuum_hysteresis_pa first"),
}


def config_conflict(config: dict[str, int]) -> ConfigConflict:
    """The first cross-parameter rule `config` breaks (ConfigConflict.NONE if none), as gs_config_conflict."""
    if config["open_angle_cdeg"] >= config["max_servo_angle_cdeg"]:
        return ConfigConflict.OPEN_NOT_BELOW_MAX     # grip_open would drive past the closing cap
    if config["contact_threshold_mn"] >= config["max_grip_force_mn"]:
        return ConfigConflict.CONTACT_NOT_BELOW_FORCE_LIMIT   # contact could never be what ends closing
    if config["vacuum_seal_threshold_pa"] + config["vacuum_hysteresis_pa"] >= 0:
        return ConfigConflict.SEAL_RELEASE_NOT_BELOW_ZERO   # a seal could never be lost
    return ConfigConflict.NONE


def conflict_text(conflict: ConfigConflict | int) -> str:
    """One line naming a conflict and its fix (the detail of a config_conflict nak)."""
    if int(conflict) not in CONFLICT_TEXT:
        return f"{int(conflict)} (a rule unknown to this host: update gripsense)"
    rule, fix = CONFLICT_TEXT[ConfigConflict(int(conflict))]
    return f"{ConfigConflict(int(conflict)).name.lower()}: {rule}; {fix}"


def config_valid(config: dict[str, int]) -> bool:
    """Every parameter present and in range, and no cross-parameter rule broken (gs_config_valid)."""
    return (set(config) == set(g.CONFIG_PARAMS)
            and all(config_problem(name, value) is None for name, value in config.items())
            and config_conflict(config) == ConfigConflict.NONE)


def config_write_order(current: dict[str, int], wanted: dict[str, int]) -> list[str] | None:
    """An order to set `wanted` over `current` that never passes through a conflict (None if there is none).

    Each rule ties two parameters; with both ends whole-valid, one of the two orders of a pair is always
    safe, so picking the first parameter that keeps the config valid never gets stuck.
    """
    config, left, order = dict(current), [n for n in wanted if wanted[n] != current.get(n)], []
    while left:
        for name in left:
            if config_conflict({**config, name: wanted[name]}) == ConfigConflict.NONE:
                break
        else:
            return None
        config[name] = wanted[name]
        left.remove(name)
        order.append(name)
    return order


def pulse_us(angle_cdeg: int) -> int:
    """Servo pulse width for a commanded angle: 500 + round(angle / 9) as (angle + 4) // 9."""
    return SERVO_PULSE_MIN_US + (angle_cdeg + 4) // CDEG_PER_US


def pressure_pa(adc: int) -> tuple[int, int]:
    """(gauge pressure in Pa, millivolts) of the pressure channel: mv = adc*5000 >> 10, 0.5 V = -100 kPa, 4.5 V = 0."""
    mv = (adc * 5000) >> 10
    return (mv - 500) * 25 - 100000, mv


@dataclass
class Event:
    """One event frame's content; t is the sample index (= time_ms)."""

    t: int
    index: int
    kind: EventKind
    detail: int = 0
    value: int = 0

    def to_dict(self) -> dict:
        return {"t": self.t, "index": self.index, "kind": self.kind.name.lower(),
                "detail": self.detail, "value": self.value}


@dataclass
class Reply:
    """A command's outcome: ack, nak (status, detail) or a named reply message with fields."""

    name: str
    fields: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def ack(cls) -> "Reply":
        return cls("ack")

    @classmethod
    def nak(cls, status: Status, detail: int = 0) -> "Reply":
        return cls("nak", {"status": status, "detail": detail})

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"reply": self.name}
        if self.name == "nak":
            out["status"] = Status(self.fields["status"]).name.lower()
            out["detail"] = self.fields["detail"]
        return out


@dataclass
class SampleResult:
    """What one sample produced."""

    t: int
    forces_mn: list[int]
    determinant: int | None
    servo_cdeg: int | None
    telemetry: dict[str, Any] | None
    events: list[Event]
    adc: list[int] | None = None


class GripCore:
    """The firmware behaviour: state machine, detector, limits, vacuum, host watchdog."""

    def __init__(self, config: dict[str, int] | None = None,
                 calibration: list[FsrCalibration] | None = None,
                 pressure_sensor: bool = True, reset_cause: g.ResetCause = g.ResetCause.POWER_ON):
        # A stored config that is not whole-valid is not used, as gs_store_load does: defaults and a fault.
        stored_bad = config is not None and not config_valid(config)
        self.config = dict(DEFAULT_CONFIG if config is None or stored_bad else config)
        self.calibration = list(calibration or [FsrCalibration() for _ in range(g.FSR_CHANNELS)])
        self.pressure_sensor = pressure_sensor
        self.t = 0
        self.state = GripState.OPEN
        self.angle: int | None = None   # commanded servo angle, cdeg; None = not driven since reset
        self._acc = 0                   # closing ramp accumulator, 1/1000 cdeg
        self._target = 0                # compensation ramp target, cdeg
        self._ramp = False
        self._ramp_start = 0
        self.compensations = 0
        self._lift_ignore = 0
        self._holdoff_until = 0
        self.detector = SlipDetector()
        self._last_host_t = 0
        self._host_lost = False
        self._sealed = False
        self._pressure_fault = False
        self.pressure = 0
        self.forces = [0] * g.FSR_CHANNELS
        self._event_index = 0
        self._events: list[Event] = []
        self.eeprom: dict[str, Any] | None = None
        self._emit(EventKind.BOOT, int(reset_cause), 0)
        if stored_bad:
            self._emit(EventKind.FAULT, int(g.FaultCode.EEPROM_CORRUPT), 0)

    # -- commands -------------------------------------------------------------------------------

    def note_host_frame(self) -> None:
        """A valid frame from the host arrived: re-arm the host_lost watchdog."""
        self._last_host_t = self.t
        self._host_lost = False

    def handle(self, name: str, fields: dict[str, Any]) -> Reply:
        """Carry out one request (identify and link_stats are the protocol layer's); returns the reply."""
        handler = getattr(self, f"_cmd_{name}", None)
        if handler is None:
            return Reply.nak(Status.UNKNOWN_MESSAGE)
        return handler(fields)

    def _cmd_heartbeat(self, f):
        return Reply.ack()

    def _param(self, param) -> str | None:
        return PARAM_NAMES.get(int(param))

    def _cmd_config_get(self, f):
        name = self._param(f["param"])
        if name is None:
            return Reply.nak(Status.UNKNOWN_PARAM, int(f["param"]) & 0xFF)
        return Reply("config_value", {"param": int(f["param"]), "value": self.config[name]})

    def _cmd_config_set(self, f):
        name = self._param(f["param"])
        if name is None:
            return Reply.nak(Status.UNKNOWN_PARAM, int(f["param"]) & 0xFF)
        if config_problem(name, f["value"]) is not None:
            return Reply.nak(Status.BAD_VALUE, 1)
        conflict = config_conflict({**self.config, name: f["value"]})
        if conflict != ConfigConflict.NONE:
            return Reply.nak(Status.CONFIG_CONFLICT, int(conflict))
        self.config[name] = f["value"]
        return Reply.ack()

    def _cmd_config_reset(self, f):
        self.config = dict(DEFAULT_CONFIG)
        return Reply.ack()

    def _cmd_config_save(self, f):
        self.eeprom = {"config": dict(self.config), "calibration": list(self.calibration)}
        return Reply.ack()

    def _cmd_fsr_calibration_get(self, f):
        ch = f["channel"]
        if ch >= g.FSR_CHANNELS:
            return Reply.nak(Status.BAD_VALUE, 0)
        cal = self.calibration[ch]
        return Reply("fsr_calibration", {"channel": ch, "adc_counts": list(cal.adc_counts),
                                         "force_mn": list(cal.force_mn)})

    def _cmd_fsr_calibration_set(self, f):
        if f["channel"] >= g.FSR_CHANNELS:
            return Reply.nak(Status.BAD_VALUE, 0)
        problem = table_problem(f["adc_counts"], f["force_mn"])
        if problem is not None:
            return Reply.nak(Status.BAD_VALUE, problem[0])
        self.calibration[f["channel"]] = FsrCalibration(tuple(f["adc_counts"]), tuple(f["force_mn"]))
        return Reply.ack()

    def _cmd_grip_close(self, f):
        if self.state != GripState.OPEN:
            return Reply.nak(Status.BAD_STATE, int(self.state))
        if self.angle is None:
            self.angle = self._open_angle()
        self._acc = self.angle * 1000
        self.compensations = 0
        self._lift_ignore = 0
        self._holdoff_until = 0
        self._ramp = False
        self.detector = SlipDetector()
        self.state = GripState.CLOSING
        return Reply.ack()

    def _cmd_grip_lift(self, f):
        if self.state not in (GripState.HOLDING, GripState.COMPENSATING):
            return Reply.nak(Status.BAD_STATE, int(self.state))
        # blind for as many r values as the paper's ignore_after_lift non-overlapping windows held
        self._lift_ignore = self.config["ignore_after_lift"] * self.detector.window
        self._emit(EventKind.LIFTED, 0, self.config["ignore_after_lift"])
        return Reply.ack()

    def _cmd_grip_open(self, f):
        if self.angle is None:
            self.angle = self._open_angle()
        self._emit(EventKind.RELEASED, 0, self.angle)
        self._ramp = False
        self.detector = SlipDetector()
        self.state = GripState.OPENING
        return Reply.ack()

    def _cmd_grip_hold(self, f):
        if self.state == GripState.CLOSING or self.state == GripState.OPENING:
            self.state = GripState.OPEN
        elif self.state == GripState.COMPENSATING:
            self._ramp = False
            self.state = GripState.HOLDING   # the hold-off timer keeps running
        return Reply.ack()

    def _cmd_servo_raw(self, f):
        if self.state != GripState.OPEN:
            return Reply.nak(Status.BAD_STATE, int(self.state))
        pulse = f["pulse_us"]
        if not SERVO_PULSE_MIN_US <= pulse <= SERVO_PULSE_MAX_US:
            return Reply.nak(Status.BAD_VALUE, 0)
        self.angle = self._capped((pulse - SERVO_PULSE_MIN_US) * CDEG_PER_US)
        return Reply.ack()

    def resume_pulse(self, pulse: int) -> None:
        """After a reset the board kept producing `pulse` (us): its angle is the commanded one, state OPEN
        (gs_app_resume_pulse; BEHAVIOUR.md section 7, "Reset")."""
        self.angle = self._capped(max(0, (pulse - SERVO_PULSE_MIN_US) * CDEG_PER_US))

    def _capped(self, angle: int) -> int:
        """Every commanded angle passes through here: [0, max_servo_angle_cdeg] in every state and direction."""
        return min(max(angle, 0), self.config["max_servo_angle_cdeg"])

    def _open_angle(self) -> int:
        """The angle the jaws open to: open_angle_cdeg, which a whole-valid config keeps below the cap."""
        return self._capped(self.config["open_angle_cdeg"])

    # -- samples --------------------------------------------------------------------------------

    def step(self, adc: list[int]) -> SampleResult:
        """Process one sample of the nine ADC channels (counts 0-1023); then t advances by one."""
        t = self.t
        cfg = self.config
        forces = [self.calibration[i].to_mn(adc[i]) for i in range(g.FSR_CHANNELS)]
        total = sum(forces)
        self.forces = forces
        determinant = None
        if self.angle is not None:
            self.angle = self._capped(self.angle)   # a lowered max_servo_angle_cdeg takes effect at once

        if self.state in (GripState.CLOSING, GripState.HOLDING, GripState.COMPENSATING):
            # not while open or opening: a shorted sensor must never stop a release
            for ch in range(g.FSR_CHANNELS):
                if adc[ch] >= ADC_FULL_SCALE:
                    self._emit(EventKind.FAULT, int(g.FaultCode.SENSOR_SATURATED), ch)
                    self._ramp = False
                    self.state = GripState.FAULT
                    break

        if self.state == GripState.CLOSING:
            self._closing(forces, total)
        elif self.state in (GripState.HOLDING, GripState.COMPENSATING):
            determinant = self._holding(t, forces, total)
        elif self.state == GripState.OPENING:
            self._opening(total)

        if self.pressure_sensor:
            self._vacuum(adc[g.FSR_CHANNELS])

        if (self.state in (GripState.HOLDING, GripState.COMPENSATING) and not self._host_lost
                and t - self._last_host_t >= cfg["host_timeout_ms"]):
            self._host_lost = True
            self._emit(EventKind.HOST_LOST, 0, t - self._last_host_t)

        telemetry = None
        rate = cfg["telemetry_rate_hz"]
        if rate and t % (SAMPLE_RATE_HZ // rate) == 0:
            telemetry = self.telemetry()

        events, self._events = self._events, []
        self.t += 1
        return SampleResult(t, forces, determinant, self.angle, telemetry, events, list(adc))

    def _closing(self, forces, total) -> None:
        cfg = self.config
        threshold = cfg["contact_threshold_mn"]
        best = max(range(g.FSR_CHANNELS), key=lambda i: (forces[i], -i))
        if forces[best] >= threshold:
            self._emit(EventKind.CONTACT, best, forces[best])
            self._start_holding(forces)
            return
        if total >= cfg["max_grip_force_mn"]:
            self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_GRIP_FORCE), total)
            self._start_holding(forces)
            return
        self._acc += cfg["closing_speed_cdeg_per_s"]
        angle = self._acc // 1000
        if angle >= cfg["max_servo_angle_cdeg"]:
            self.angle = cfg["max_servo_angle_cdeg"]
            self._emit(EventKind.LIMIT_REACHED, int(Limit.NO_CONTACT), self.angle)
            self.state = GripState.OPEN
        else:
            self.angle = angle

    def _opening(self, total) -> None:
        target = self._open_angle()
        if self.angle == target:
            self.state = GripState.OPEN
        elif self.angle > target:
            self.angle = max(self.angle - OPENING_RAMP_CDEG, target)
        elif total >= self.config["max_grip_force_mn"]:
            # an open angle beyond the held angle closes the jaws: the force limit stops it as in closing
            self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_GRIP_FORCE), total)
            self.state = GripState.OPEN
        else:
            self.angle = min(self.angle + OPENING_RAMP_CDEG, target)

    def _start_holding(self, forces) -> None:
        self.state = GripState.HOLDING
        self.detector.capture(forces, self.config["correlation_window"])

    def _holding(self, t, forces, total) -> int | None:
        cfg = self.config
        determinant = None
        lift_blind = False
        if not self.detector.has_reference:
            self.detector.capture(forces, cfg["correlation_window"])   # X had zero variance: retry
        else:
            determinant = self.detector.update(forces)
            lift_blind = self._lift_ignore > 0           # counts r values, whether a window ends or not
            if lift_blind:
                self._lift_ignore -= 1
        if determinant is not None:
            ignored = self.state == GripState.COMPENSATING or t < self._holdoff_until or lift_blind
            if not ignored and determinant > cfg["slip_threshold_micro"]:
                self._slip(t, determinant, total)
        if self.state == GripState.COMPENSATING:
            if self._ramp:
                if total >= cfg["max_grip_force_mn"]:
                    self._ramp = False
                    self.angle = self._capped(max(self._ramp_start, self.angle - FORCE_LIMIT_BACKOFF_CDEG))
                    self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_GRIP_FORCE), total)
                else:
                    target = self._capped(self._target)   # the cap may have been lowered since the step began
                    self.angle = min(self.angle + COMPENSATION_RAMP_CDEG, target)
                    self._ramp = self.angle != target
            if not self._ramp and t + 1 >= self._holdoff_until:
                self.state = GripState.HOLDING
        return determinant

    def _slip(self, t, determinant, total) -> None:
        cfg = self.config
        self._emit(EventKind.SLIP_DETECTED, 0, min(determinant, INT32_MAX))
        self._holdoff_until = t + cfg["holdoff_after_compensation_ms"]
        if self.compensations >= cfg["max_compensations"]:
            self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_COMPENSATIONS), self.compensations)
            return
        if total >= cfg["max_grip_force_mn"]:
            self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_GRIP_FORCE), total)
            return
        if self.angle >= cfg["max_servo_angle_cdeg"]:
            self._emit(EventKind.LIMIT_REACHED, int(Limit.MAX_SERVO_ANGLE), self.angle)
            return
        self._ramp_start = self.angle
        self._target = min(self.angle + cfg["compensation_step_cdeg"], cfg["max_servo_angle_cdeg"])
        self.compensations += 1
        self._emit(EventKind.COMPENSATION_APPLIED, self.compensations, self._target)
        self._ramp = True
        self.state = GripState.COMPENSATING

    def _vacuum(self, adc) -> None:
        cfg = self.config
        p, mv = pressure_pa(adc)
        self.pressure = p
        if not PRESSURE_MV_MIN <= mv <= PRESSURE_MV_MAX:
            if not self._pressure_fault:
                self._pressure_fault = True
                self._emit(EventKind.FAULT, int(g.FaultCode.PRESSURE_SENSOR), mv)
            return
        self._pressure_fault = False
        if not self._sealed and p <= cfg["vacuum_seal_threshold_pa"]:
            self._sealed = True
            self._emit(EventKind.VACUUM_SEALED, 0, p)
        elif self._sealed and p > cfg["vacuum_seal_threshold_pa"] + cfg["vacuum_hysteresis_pa"]:
            self._sealed = False
            self._emit(EventKind.VACUUM_LEAK, 0, p)

    def telemetry(self) -> dict[str, Any]:
        """The telemetry frame's fields for the current sample."""
        return {"time_ms": self.t & 0xFFFFFFFF, "force_mn": list(self.forces),
                "correlation_q15": self.detector.r_q15,
                "slip_determinant_micro": self.detector.last_determinant,
                "state": int(self.state), "servo_angle_cdeg": -1 if self.angle is None else self.angle,
                "vacuum_pressure_pa": self.pressure}

    def _emit(self, kind: EventKind, detail: int, value: int) -> None:
        self._events.append(Event(self.t, self._event_index, kind, detail, value))
        self._event_index = (self._event_index + 1) & 0xFFFF

    def take_events(self) -> list[Event]:
        """Events emitted outside step() (boot, command handling) since the last call."""
        events, self._events = self._events, []
        return events
