"""The pick's view of the gripper board: grip commands, the events they cause, and the traces.

Works over any GripperLink (the real board, the emulator, the AVR image in simavr). Slip
detection and compensation run on the board; the host starts the grip, notifies the lift,
releases, and records what the board reports. Times are firmware seconds since the session began.
"""

from __future__ import annotations

import math
import threading

from gripsense.errors import HardwareError
from gripsense.protocol import generated as g
from gripsense.protocol.codec import Message
from gripsense.protocol.errors import BoardReset, LinkError
from gripsense.protocol.link import GripperLink
from gripsense.protocol.units import TelemetrySample, event_record
from gripsense.slip.analyze import Trace
from gripsense.slip.record import phase_name

# The board declares contact when one sensor reaches the contact threshold (the paper's rule), so
# a jaw that meets an off-centre object first (a ball rolled aside, a cup pushed) can end the
# closing while the other jaw is still millimetres off; the hold then grips air on that side
# (measured on the MuJoCo world: a ball 3 mm off centre, the pads 0.3 mm clear of it after the
# first step). After the settle the host checks that each jaw's sensors carry at least the
# contact threshold and otherwise opens and closes again, the object now pushed between them.
MAX_REGRIPS = 2
# A grip that slips and is caught again (the paper's Fig. 11) dips below the contact threshold for
# single 5 ms samples while the pads slide; an object that left the jaws reads nothing for good.
LOST_S = 0.25
LEFT_JAW, RIGHT_JAW = slice(0, 4), slice(4, 8)      # FSR channels 0-3 on the left jaw, 4-7 on the right

# Events after which the pick cannot go on: a board that restarted has lost the grip's state (its
# servo is not driven, its settings are the saved ones) and a faulted one cannot be trusted to
# hold or sense. The pick stops the arm where it is and does not open the gripper (it may still
# hold the object), re-identifies the board and fails with the board's own reason.
BOARD_ALARMS = ("boot", "fault")
# How long the diagnosis of a reset met as a version_mismatch waits for the boot event still on its way.
BOOT_EVENT_WAIT_S = 0.1
# What each reset cause (the boot event's detail, board_status.reset_cause) means: (in short, what to check).
RESET_WHY = {
    g.ResetCause.POWER_ON: ("power", "it lost its supply, check the USB cable and the 5 V rail"),
    g.ResetCause.EXTERNAL: ("its reset pin", "another program opened its serial port, or the reset button was pressed"),
    g.ResetCause.BROWN_OUT: ("power", "its supply dipped below the brown-out level, check the servo's supply and wiring"),
    g.ResetCause.WATCHDOG: ("power or watchdog", "the watchdog restarted a stalled firmware, keep the run folder for a bug report"),
    g.ResetCause.UNKNOWN: ("power or watchdog", "check the supply and the cable"),
}
# board_status.config_source after a reset, where it says more than "the saved settings, as before".
CONFIG_SOURCE_NOTE = {
    g.ConfigSource.EEPROM_OLDER_COPY: ", and it came back on the older saved copy of its settings (the newest was bad)",
    g.ConfigSource.DEFAULTS_CORRUPT: ", and it came back on default settings (its saved ones failed their check)",
}
# What each fault (the fault event's detail; {value} is its value) means and what to check.
FAULT_WHY = {
    g.FaultCode.SENSOR_SATURATED: "FSR channel {value} reads full scale: check it and its wiring for a short",
    g.FaultCode.SENSOR_DEAD: "FSR channel {value} reads open circuit: check its connector",
    g.FaultCode.EEPROM_CORRUPT: "its stored settings failed their check and it runs on defaults: calibrate and save again",
    g.FaultCode.ADC_OVERRUN: "a sample period overran: the firmware missed its 1 kHz rate",
    g.FaultCode.PRESSURE_SENSOR: "the pressure sensor reads {value} mV, outside 400-4600 mV: check its wiring",
}


# The jaws' opening for one target (issue 16): its width at the grasp (`clearing.choose.jaw_width_m`,
# about the grasp's centre as the cloud has it) plus PREOPEN_CLEARANCE_M on each side, never past
# the full opening. What eats the clearance on one side is where the cloud (and the grasp on it)
# lies off the world, which no width measured on the cloud shows; on the realistic profile, each
# error at the top of its range: hand-eye 3 mm and 0.5 deg (3.9 mm at the camera's 0.45 m),
# principal point 3 px (2.2 mm), TCP 1 mm, arm 0.5 mm, the cloud's noise at the flanks ~1 mm, the
# servo's zero offset and half its backlash (2.5 deg, ~1 mm of a jaw near the narrow angles): 5.7 mm
# root-sum-square. 8 mm leaves 2 mm over that. The cell's jaw_clearance_m (5 mm) was too little:
# bench scene 0's paper cup, its grasp 4.8 mm off its true centre, had both pads land on its rim
# (16 N, crushed). The pads' silicone does not narrow the gap coming down (pad face to pad face,
# uncompressed), and the approach descends straight (the width covers the tips up to the palm, a
# leaning target included).
PREOPEN_CLEARANCE_M = 0.008


CLOSE_MARGIN_S = 1.0           # a close's travel time plus this, before no event at all is a board fault
# A firm first grip (`firm_close`) stops at a higher contact threshold than the paper's; where the
# servo stalls before any one sensor reaches it (a wide face spreads the squeeze over four
# sensors: a lone wooden block's firmest sensor stood at 2.7 N under 3 N), the board would close on
# with no contact and no limit until the host calls it a fault. Once a sensor has read the paper's
# threshold this long, the host lowers the board's threshold to it, and the board declares contact
# on its next sample: the grip is then the stall's, the firmest this servo gives. From a touch to a
# 3 N grip the servo closes about 5 degrees, 0.17 s at 30 deg/s.
FIRM_WAIT_S = 0.5


def jaw_opening_m(width_m: float, jaw) -> float:
    """The pad-to-pad gap the jaws come down with on a target `width_m` wide (`jaw`: grasp.fit.JawGeometry)."""
    return min(max(width_m, 0.0) + 2.0 * PREOPEN_CLEARANCE_M, jaw.opening_m)


def servo_model(cell, simulated: bool):
    """The servo angle-to-gap map for the jaws' opening: the cell's servo calibration; with none, in
    the simulation, the nominal linkage the world is built on (`ServoModel()`). None on the bench
    without a calibration file: a unit's zero and linkage differ from the nominal one by more
    than the clearance, so the bench keeps the board's own open angle (the full opening)."""
    from gripsense.calibration.servo import ServoModel, load_servo_calibration
    if cell.calibration.servo is not None:
        return load_servo_calibration(cell.calibration.servo)
    return ServoModel() if simulated else None


def open_angle_cdeg(model, gap_m: float, max_angle_cdeg: int) -> int:
    """open_angle_cdeg for a pad-to-pad gap: never past the model's full opening (0 deg), rounded to
    the open side (the gap never below the one asked), below the board's closing cap (a config
    conflict otherwise); where the cap stops short of the gap, just below the cap (wider)."""
    cap = (max_angle_cdeg - 1) / 100.0
    gap = min(gap_m, float(model.gap_at_angle_m(0.0)))
    if gap <= float(model.gap_at_angle_m(cap)):
        return max_angle_cdeg - 1
    return max(0, int(math.floor(model.angle_for_gap_deg(gap, cap) * 100.0)))


class BoardEventError(HardwareError):
    """The gripper board reset or reported a fault during the pick; the message is the reason."""


class GripperSession:
    """Commands and recordings of one pick."""

    def __init__(self, link: GripperLink, clock, telemetry_hz: int = 200, on_alarm=None):
        """`on_alarm()` is called once, from the link's reader thread, when the first BOARD_ALARMS
        event arrives (the bench pick passes the arm's stop: a move under way stops there and then)."""
        self.link, self.clock = link, clock
        self._on_alarm = on_alarm
        self.events: list[dict] = []
        self.samples: list[tuple[float, TelemetrySample]] = []
        self._phases: list[str] = []     # the trace phase of each sample (slip analyze's names)
        self._lock = threading.Lock()
        self._t0_ms: int | None = None
        self._unsubscribe = link.subscribe(self._on_message)
        link.config_set("telemetry_rate_hz", telemetry_hz)
        self.slip_threshold = link.config_get("slip_threshold_micro") / 1e6
        self.correlation_window = link.config_get("correlation_window")
        self.contact_threshold_n = link.config_get("contact_threshold_mn") / 1000.0
        self.regrips = 0                  # re-grips of this pick (MAX_REGRIPS)
        self._firm_mn: int | None = None  # the firm first grip's threshold (`firm_close`), None: the paper's
        self.firm_fallbacks = 0           # closes that fell back from the firm threshold to the paper's
        self.phase = "during the pick"    # for the reasons: "while carrying" once the jaws or the cup hold it
        self._alarm: dict | None = None   # the first BOARD_ALARMS event of this pick
        self._resets_at_start = link.board_resets

    def close(self) -> None:
        self._unsubscribe()

    def _seconds(self, time_ms: int) -> float:
        if self._t0_ms is None:
            self._t0_ms = time_ms
        return (time_ms - self._t0_ms) / 1000.0

    def _on_message(self, msg: Message) -> None:
        if self._record(msg) and self._on_alarm is not None:
            self._on_alarm()

    def _record(self, msg: Message) -> bool:
        """Keep a telemetry sample or an event; True for the pick's first BOARD_ALARMS event."""
        with self._lock:
            if msg.name == "telemetry":
                if self._alarm is not None and self._alarm["kind"] == "boot":
                    return False          # a restarted board's clock starts at 0 again: the trace ends at the reset
                self.samples.append((self._seconds(msg["time_ms"]), TelemetrySample.from_message(msg)))
                self._phases.append(phase_name(msg["state"]))
            elif msg.name == "event":
                event = event_record(msg.fields, self._seconds(msg["time_ms"]))
                self.events.append(event)
                if event["kind"] in BOARD_ALARMS and self._alarm is None:
                    self._alarm = event
                    return True
        return False

    # -- board events that end the pick ----------------------------------------------------------
    def board_alarm(self) -> bool:
        """Has the board reset (a boot event, or a version_mismatch the link took for a reset) or
        reported a fault since the pick began?"""
        with self._lock:
            return self._alarm is not None or self.link.board_resets > self._resets_at_start

    def check_board(self) -> None:
        """Before any further motion or grip command: raise BoardEventError where the board reset or faulted."""
        if self.board_alarm():
            raise BoardEventError(self.diagnose())

    def board_error(self, exc: HardwareError) -> HardwareError:
        """The error a failed step ends the pick with: the board's own reason where it reset or
        faulted (a link error is then only its symptom), else `exc` itself."""
        if isinstance(exc, BoardEventError) or not (isinstance(exc, BoardReset) or self.board_alarm()):
            return exc
        return BoardEventError(self.diagnose())

    def diagnose(self) -> str:
        """Re-identify the board after a reset and say why the pick stopped (the reason of its result)."""
        with self._lock:
            alarm = self._alarm
        if alarm is not None and alarm["kind"] == "fault":
            return self._fault_reason(alarm)
        status = self._reidentified_status()
        if alarm is None:
            alarm = self._await_boot_event()
        cause = status.get("reset_cause", alarm["detail"] if alarm is not None else None)
        return reset_reason(self.phase, cause, status.get("config_source", self._source_from_events()))

    def _source_from_events(self) -> int | None:
        """Without board_status: a boot followed by fault eeprom_corrupt came back on defaults."""
        with self._lock:
            corrupt = any(e["kind"] == "fault" and e["detail"] == g.FaultCode.EEPROM_CORRUPT for e in self.events)
        return g.ConfigSource.DEFAULTS_CORRUPT if corrupt else None

    def _reidentified_status(self) -> dict:
        """board_status after a reset ({} where the board does not know the request or does not
        answer): the link re-identified it already where a request met the reset."""
        try:
            if self.link.board_resets == self._resets_at_start:
                self.link.handshake()
            return dict(self.link.request("board_status_get").fields)
        except LinkError:
            return {}

    def _await_boot_event(self) -> dict | None:
        """The boot event where a request met the reset first: the board sent it before its reply,
        but a latent link (or the simulation's immediate barrier replies) may still carry it."""
        t_end = self.clock.now() + BOOT_EVENT_WAIT_S
        try:
            while self._alarm is None and self.clock.now() < t_end:
                self.clock.wait(0.01)
        except LinkError:
            pass                          # a board that no longer answers: the reason says the cause is unknown
        with self._lock:
            return self._alarm

    def _fault_reason(self, alarm: dict) -> str:
        code = alarm["detail"]
        why = FAULT_WHY.get(code, "see firmware/BEHAVIOUR.md section 7").format(value=alarm["value"])
        name = _enum_name(g.FaultCode, code)
        return f"the gripper board reported a fault {self.phase}: {name} ({why})"

    def kinds(self, since: int = 0) -> list[str]:
        with self._lock:
            return [e["kind"] for e in self.events[since:]]

    def state(self) -> str:
        with self._lock:
            return self.samples[-1][1].state if self.samples else "unknown"

    def disable_compensation(self) -> None:
        """The ablation: the board holds its first grip and never compensates."""
        self.link.config_set("max_compensations", 0)

    def close_timeout_s(self) -> float:
        """How long a close may take before its silence is a fault: the board's travel from its
        open angle to its limit at its closing speed (the default board: 120 deg at 30 deg/s, 4 s),
        and CLOSE_MARGIN_S for the servo's lag and the link."""
        get = self.link.config_get
        travel_cdeg = max(0, get("max_servo_angle_cdeg") - get("open_angle_cdeg"))
        return travel_cdeg / get("closing_speed_cdeg_per_s") + CLOSE_MARGIN_S

    def firm_close(self, threshold_mn: int) -> None:
        """Let the closes of this pick stop at `threshold_mn` on one sensor, falling back to the
        paper's contact threshold (`contact_threshold_n`) FIRM_WAIT_S after a sensor first read it."""
        self._firm_mn = int(threshold_mn)
        self.link.config_set("contact_threshold_mn", self._firm_mn)

    def close_until_contact(self, timeout_s: float | None = None, settle_s: float = 0.3,
                            max_regrips: int | None = None, recentre=None) -> bool:
        """Stage 1: close until the board reports contact, then let the grip settle; open and
        close again (at most `max_regrips` times) while a jaw carries less than the contact
        threshold (`MAX_REGRIPS`). False: no contact. True after the last try even with a jaw
        unloaded: the carry check (`lost_while_carrying`) then judges the grip. `timeout_s` (None:
        `close_timeout_s`): no contact and no limit event by then is a fault of the board.
        `recentre(side, servo_angle_rad)`, called once the jaws are open again before each re-grip:
        the object is off-centre towards `side` (+1: the left jaw, channels 0-3, carried more; -1:
        the right) and the jaws stood at that servo angle when they stopped on it."""
        max_regrips = MAX_REGRIPS if max_regrips is None else max_regrips
        timeout_s = self.close_timeout_s() if timeout_s is None else timeout_s
        for attempt in range(max_regrips + 1):
            started = self.sample_count()
            if not self._close_once(timeout_s, settle_s):
                return False
            if attempt == max_regrips or self.both_jaws_loaded():
                return True
            self.regrips += 1
            side, angle = self._loaded_side(started)
            self.release()
            if recentre is not None:
                recentre(side, angle)
        return True

    def _force_limited(self, since: int) -> bool:
        """Did the board report the summed force at max_grip_force_mn since event `since`?"""
        with self._lock:
            return any(e["kind"] == "limit_reached" and e["detail"] == int(g.Limit.MAX_GRIP_FORCE)
                       for e in self.events[since:])

    def _peak_since(self, since: int) -> float:
        """The highest single sensor force (N) in the telemetry since sample `since`; 0 for none."""
        with self._lock:
            recent = [s for _, s in self.samples[since:]]
        return max((max(s.forces_n) for s in recent), default=0.0)

    def _loaded_side(self, since: int) -> tuple[int, float]:
        """(+1 where the left jaw's peak since sample `since` (the close's start) beats the right's, else -1;
        the servo angle of the latest telemetry). Peaks, not the latest sample: the one pad's force
        flickers as the board compensates (both read 0 for single samples)."""
        with self._lock:
            recent = [s for _, s in self.samples[since:]] or [self.samples[-1][1]]
        left = max(sum(s.forces_n[LEFT_JAW]) for s in recent)
        right = max(sum(s.forces_n[RIGHT_JAW]) for s in recent)
        return (1 if left >= right else -1), float(recent[-1].servo_angle_rad)

    def both_jaws_loaded(self) -> bool:
        """Does each jaw's summed force in the latest telemetry reach the contact threshold?"""
        with self._lock:
            if not self.samples:
                return False
            forces = self.samples[-1][1].forces_n
        return min(sum(forces[LEFT_JAW]), sum(forces[RIGHT_JAW])) >= self.contact_threshold_n

    def _close_once(self, timeout_s: float, settle_s: float) -> bool:
        seen, started = len(self.events), self.sample_count()
        paper_mn = round(self.contact_threshold_n * 1000)
        firm = self._firm_mn is not None and self._firm_mn > paper_mn
        if firm:
            self.link.config_set("contact_threshold_mn", self._firm_mn)   # a re-grip's close is firm again
        touched = None                   # when a sensor first read the paper's threshold in this close
        self.link.grip_close()
        t_end = self.clock.now() + timeout_s
        while self.clock.now() < t_end:
            self.clock.wait(0.01)
            self.check_board()
            new = self.kinds(seen)
            # the summed force at its limit before one sensor read the threshold (a firm first grip on
            # a face that loads all eight) ends the close too: the board holds there (BEHAVIOUR.md
            # section 4, CLOSING (b)). Taken for a fault, it ended seed 1's clearing tables 4 and 5
            # at their first attempt (a drawn box: eight sensors at 2.6 N each, 20.6 N summed)
            if "contact" in new or self._force_limited(seen):
                self.clock.wait(settle_s)
                return True
            if "limit_reached" in new and self.state() == "open":
                return False   # closed to the angle limit without touching anything
            if firm:
                if touched is None and self._peak_since(started) >= self.contact_threshold_n:
                    touched = self.clock.now()
                elif touched is not None and self.clock.now() - touched >= FIRM_WAIT_S:
                    self.link.config_set("contact_threshold_mn", paper_mn)
                    self.firm_fallbacks += 1
                    firm = False         # once per close
        raise HardwareError(f"the gripper board reported neither contact nor a limit within {timeout_s:g} s "
                            "of grip_close: check the servo supply and the FSR wiring")

    def notify_lift(self) -> None:
        self.check_board()
        self.link.grip_lift()

    def release(self, timeout_s: float = 3.0) -> None:
        self.check_board()                # never open a gripper whose board reset or faulted: it may hold the object
        self.link.grip_open()
        self.wait_open(timeout_s)

    def wait_open(self, timeout_s: float = 3.0) -> None:
        """Until the board reports the jaws open (at its open angle), at most `timeout_s`."""
        t_end = self.clock.now() + timeout_s
        while self.clock.now() < t_end and self.state() != "open":
            self.clock.wait(0.02)

    def preopen(self, angle_cdeg: int) -> None:
        """Set the board's open angle (every release moves there until it is set again; set in RAM,
        not saved) and open to it without waiting: the jaws get there while the arm moves, and the
        close waits for them (`wait_open`)."""
        self.check_board()
        self.link.config_set("open_angle_cdeg", angle_cdeg)
        self.link.grip_open()

    def lost_while_carrying(self, contact_threshold_n: float, until_sample: int | None = None) -> bool:
        """Between the lift and the release, did the object leave the jaws (`left_the_jaws`)?

        The bench has no truth about where the object is; the sensors say whether anything is
        still between the jaws. `until_sample` (a `sample_count()` taken when the place descent
        began) ends the carry there: an object that slid a few mm in the jaws meets the table
        before the release height, and the pads then chatter on it while it stands supported.
        """
        with self._lock:
            lifted = [e["t_s"] for e in self.events if e["kind"] == "lifted"]
            released = [e["t_s"] for e in self.events if e["kind"] == "released"]
            samples = list(self.samples if until_sample is None else self.samples[:until_sample])
        if not lifted:
            return False
        return left_the_jaws(samples, lifted[0], released[-1] if released else float("inf"), contact_threshold_n)

    def sample_count(self) -> int:
        """How many telemetry samples have arrived (a mark for `lost_while_carrying`)."""
        with self._lock:
            return len(self.samples)

    def seal_seen(self, since: int) -> bool:
        return "vacuum_sealed" in self.kinds(since)

    def trace(self) -> Trace:
        """The telemetry as a force trace in the format `gripsense slip analyze` reads."""
        with self._lock:
            samples = list(zip(self.samples, self._phases))
            lifts = [e["t_s"] for e in self.events if e["kind"] == "lifted"]
        trace = Trace([], [], [])
        pending = list(lifts)
        for (t, s), phase in samples:
            if pending and t >= pending[0]:
                phase = "lift"
                pending.pop(0)
            trace.t_s.append(t)
            trace.forces_n.append(list(s.forces_n))
            trace.phase.append(phase)
        return trace

    def pressures(self) -> list[tuple[float, float]]:
        with self._lock:
            return [(t, s.vacuum_pressure_pa) for t, s in self.samples]


def left_the_jaws(samples: list[tuple[float, TelemetrySample]], lifted_t: float, released_t: float,
                  contact_threshold_n: float) -> bool:
    """Did the summed force, from 0.2 s after the lift (its own transient) to the release, stay
    under the contact threshold for LOST_S, or was it under it when the carry ended?"""
    carry = [(t, sum(s.forces_n) < contact_threshold_n) for t, s in samples if lifted_t + 0.2 <= t < released_t]
    if not carry:
        return False
    if carry[-1][1]:
        return True                       # nothing between the jaws when the carry ended
    since = None
    for t, low in carry:
        if not low:
            since = None
        elif since is None:
            since = t
        elif t - since >= LOST_S:
            return True
    return False


def reset_reason(phase: str, cause: int | None, config_source: int | None = None) -> str:
    """'the gripper board reset while carrying: power or watchdog (reset cause watchdog) - ...'; where
    board_status says its saved settings were bad, that it now runs on an older copy or defaults."""
    known = cause is not None and _enum_name(g.ResetCause, cause) != str(cause)
    short, check = RESET_WHY[g.ResetCause(cause) if known else g.ResetCause.UNKNOWN]
    name = _enum_name(g.ResetCause, cause) if known else "not reported"
    return (f"the gripper board reset {phase}: {short} (reset cause {name}) - {check}"
            + CONFIG_SOURCE_NOTE.get(config_source, ""))


def _enum_name(enum, value) -> str:
    """'watchdog' for ResetCause 3; the number itself for a value the enum lacks (a newer firmware)."""
    try:
        return enum(value).name.lower()
    except ValueError:
        return str(value)
