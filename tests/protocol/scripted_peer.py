"""A scripted firmware peer inside a pyserial loop:// port, for testing the link layer.

pyserial's loop:// returns what is written to it. ScriptedLoop intercepts the host's writes,
decodes the requests, and lets a script decide what goes back into the loop instead: a reply,
nothing (a lost frame), a duplicate, a garbled frame, unsolicited telemetry.
"""

from __future__ import annotations

import threading

from serial.urlhandler.protocol_loop import Serial as LoopSerial

from gripsense.protocol import generated as g
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame


def reply_frame(request, name: str, fields: dict | None = None) -> bytes:
    return encode_frame(name, fields or {}, request.seq, int(g.FrameFlag.REPLY))


def identify_fields(schema_hash: int = g.SCHEMA_HASH, major: int = g.PROTOCOL_MAJOR) -> dict:
    return {"protocol_major": major, "protocol_minor": g.PROTOCOL_MINOR, "schema_hash": schema_hash,
            "firmware_major": 0, "firmware_minor": 1, "firmware_patch": 0, "board": int(g.Board.NATIVE),
            "sensor_count": 8, "sample_rate_hz": 1000, "build_options": 0}


class FirmwareScript:
    """A well-behaved firmware: answers each request once, caching replies for retransmissions."""

    def __init__(self):
        self.executed: list[str] = []
        self.config = {p.id: p.default for p in g.CONFIG_PARAMS.values()}
        self._last: tuple[int, bytes] | None = None

    def __call__(self, request) -> list[bytes]:
        if self._last is not None and request.seq == self._last[0]:
            return [self._last[1]]
        frame = self.execute(request)
        self._last = (request.seq, frame)
        return [frame]

    def execute(self, request) -> bytes:
        self.executed.append(request.name)
        f = request.fields
        if request.name == "identify_request":
            return reply_frame(request, "identify_response", identify_fields())
        if request.name == "config_get":
            return reply_frame(request, "config_value", {"param": f["param"], "value": self.config[f["param"]]})
        if request.name == "config_set":
            spec = next(p for p in g.CONFIG_PARAMS.values() if p.id == f["param"])
            if not spec.min <= f["value"] <= spec.max:
                return reply_frame(request, "nak", {"status": int(g.Status.BAD_VALUE), "detail": 1})
            self.config[f["param"]] = f["value"]
        return reply_frame(request, "ack")


class ScriptedLoop(LoopSerial):
    """loop:// whose far end is `script(request) -> list of byte strings to send back`."""

    def __init__(self, script, **kwargs):
        self.script = script
        self.received: list = []
        self._peer_decoder = FrameDecoder()
        self._peer_lock = threading.Lock()
        super().__init__("loop://", timeout=kwargs.pop("timeout", 0.02), **kwargs)

    def write(self, data):
        with self._peer_lock:
            out = []
            for item in self._peer_decoder.feed(bytes(data)):
                if isinstance(item, DecodedFrame):
                    self.received.append(item.message)
                    out.extend(self.script(item.message))
        for frame in out:
            super().write(frame)
        return len(data)

    def inject(self, data: bytes) -> None:
        """Bytes from the firmware that no request caused (telemetry, events, noise)."""
        super().write(data)
