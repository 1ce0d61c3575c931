"""Record a force trace from a gripper link's telemetry (the CSV format `gripsense slip analyze` reads)."""

from __future__ import annotations

import queue
import time

from gripsense.protocol import generated as g
from gripsense.slip.analyze import Trace

PHASES = {g.GripState.OPEN: "open", g.GripState.CLOSING: "closing", g.GripState.HOLDING: "hold",
          g.GripState.COMPENSATING: "compensating", g.GripState.OPENING: "opening", g.GripState.FAULT: "fault"}


def phase_name(state) -> str:
    """The trace phase of a GripState (an unknown number is written as state<N>)."""
    try:
        return PHASES[g.GripState(state)]
    except ValueError:
        return f"state{int(state)}"


def record(link, seconds: float, telemetry_hz: int | None = 1000) -> Trace:
    """Collect telemetry for `seconds` of firmware time into a Trace.

    The first row after a `lifted` event gets phase "lift". On an emu:// port with the stepped
    clock the emulator is advanced here, so the recording takes as long as the simulation needs.
    """
    old_rate = None
    if telemetry_hz is not None:
        old_rate = link.config_get("telemetry_rate_hz")
        link.config_set("telemetry_rate_hz", telemetry_hz)
    lift_pending = False
    while True:                       # drop what arrived before the recording started ...
        try:
            old = link.messages.get_nowait()
        except queue.Empty:
            break
        if old.name == "event" and old["kind"] == g.EventKind.LIFTED:
            lift_pending = True       # ... but a lift just before it still marks the first row
    trace = Trace([], [], [])
    t0 = None
    stepped = hasattr(link.port, "advance") and getattr(link.port, "clock", "") == "stepped"
    deadline = time.monotonic() + seconds + 2.0
    try:
        while True:
            try:
                msg = link.messages.get(timeout=0.05 if stepped else 0.2)
            except queue.Empty:
                if stepped:
                    link.port.advance(0.02)   # only when everything sent so far has been read
                elif time.monotonic() > deadline:
                    break
                continue
            if msg.name == "event" and msg["kind"] == g.EventKind.LIFTED:
                lift_pending = True
            if msg.name != "telemetry":
                continue
            t = msg["time_ms"] / 1000.0
            if t0 is None:
                t0 = t
            if t - t0 >= seconds:
                break
            if trace.t_s and t <= trace.t_s[-1]:
                continue              # a firmware reset restarted its clock: keep the trace monotonic
            trace.t_s.append(t)
            trace.forces_n.append([f / 1000.0 for f in msg["force_mn"]])
            trace.phase.append("lift" if lift_pending else phase_name(msg["state"]))
            lift_pending = False
    finally:
        if old_rate is not None:
            link.config_set("telemetry_rate_hz", old_rate)
    return trace
