"""The pick's view of the gripper board: grip commands, the events they cause, and the traces.

Works over any GripperLink (the real board, the emulator, the AVR image in simavr). Slip
detection and compensation run on the board; the host starts the grip, notifies the lift,
releases, and records what the board reports. Times are firmware seconds since the session began.
"""

from __future__ import annotations

import threading

from gripsense.errors import HardwareError
from gripsense.protocol import generated as g
from gripsense.protocol.codec import Message
from gripsense.protocol.link import GripperLink
from gripsense.protocol.units import TelemetrySample
from gripsense.slip.analyze import Trace
from gripsense.slip.record import phase_name

EVENT_NAMES = {int(k): k.name.lower() for k in g.EventKind}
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


class GripperSession:
    """Commands and recordings of one pick."""

    def __init__(self, link: GripperLink, clock, telemetry_hz: int = 200):
        self.link, self.clock = link, clock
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

    def close(self) -> None:
        self._unsubscribe()

    def _seconds(self, time_ms: int) -> float:
        if self._t0_ms is None:
            self._t0_ms = time_ms
        return (time_ms - self._t0_ms) / 1000.0

    def _on_message(self, msg: Message) -> None:
        with self._lock:
            if msg.name == "telemetry":
                self.samples.append((self._seconds(msg["time_ms"]), TelemetrySample.from_message(msg)))
                self._phases.append(phase_name(msg["state"]))
            elif msg.name == "event":
                f = msg.fields
                self.events.append({"t_s": self._seconds(f["time_ms"]),
                                    "kind": EVENT_NAMES.get(int(f["kind"]), f"kind{int(f['kind'])}"),
                                    "detail": int(f["detail"]), "value": int(f["value"])})

    def kinds(self, since: int = 0) -> list[str]:
        with self._lock:
            return [e["kind"] for e in self.events[since:]]

    def state(self) -> str:
        with self._lock:
            return self.samples[-1][1].state if self.samples else "unknown"

    def disable_compensation(self) -> None:
        """The ablation: the board holds its first grip and never compensates."""
        self.link.config_set("max_compensations", 0)

    def close_until_contact(self, timeout_s: float = 4.0, settle_s: float = 0.3,
                            max_regrips: int | None = None) -> bool:
        """Stage 1: close until the board reports contact, then let the grip settle; open and
        close again (at most `max_regrips` times) while a jaw carries less than the contact
        threshold (`MAX_REGRIPS`). False: no contact. True after the last try even with a jaw
        unloaded: the carry check (`lost_while_carrying`) then judges the grip."""
        max_regrips = MAX_REGRIPS if max_regrips is None else max_regrips
        for attempt in range(max_regrips + 1):
            if not self._close_once(timeout_s, settle_s):
                return False
            if attempt == max_regrips or self.both_jaws_loaded():
                return True
            self.regrips += 1
            self.release()
        return True

    def both_jaws_loaded(self) -> bool:
        """Does each jaw's summed force in the latest telemetry reach the contact threshold?"""
        with self._lock:
            if not self.samples:
                return False
            forces = self.samples[-1][1].forces_n
        return min(sum(forces[LEFT_JAW]), sum(forces[RIGHT_JAW])) >= self.contact_threshold_n

    def _close_once(self, timeout_s: float, settle_s: float) -> bool:
        seen = len(self.events)
        self.link.grip_close()
        t_end = self.clock.now() + timeout_s
        while self.clock.now() < t_end:
            self.clock.wait(0.01)
            new = self.kinds(seen)
            if "contact" in new:
                self.clock.wait(settle_s)
                return True
            if "limit_reached" in new and self.state() == "open":
                return False   # closed to the angle limit without touching anything
        raise HardwareError(f"the gripper board reported neither contact nor a limit within {timeout_s:g} s "
                            "of grip_close: check the servo supply and the FSR wiring")

    def notify_lift(self) -> None:
        self.link.grip_lift()

    def release(self, timeout_s: float = 3.0) -> None:
        self.link.grip_open()
        t_end = self.clock.now() + timeout_s
        while self.clock.now() < t_end and self.state() != "open":
            self.clock.wait(0.02)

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
