"""Frames on the wire: header + payload + CRC-16/XMODEM, COBS-encoded, ended by one 0x00.

FrameDecoder is the receiver described in protocol/README.md: it never raises on input,
drops what it cannot hold, and counts every kind of error.
"""

from __future__ import annotations

from dataclasses import dataclass, field, asdict

from cobs import cobs

from gripsense.protocol import generated as g
from gripsense.protocol.codec import CodecError, Message, decode_payload, encode_payload, spec_for
from gripsense.protocol.crc import crc16_xmodem

DELIMITER = b"\x00"
# Header flag bits that have a meaning; the others are reserved and always 0 (protocol/README.md).
KNOWN_FLAGS = int(g.FrameFlag.REPLY | g.FrameFlag.RETRANSMIT)


def encode_frame(name: str, fields: dict, seq: int = 0, flags: int = 0) -> bytes:
    """The exact bytes on the wire for one message, ending with the 0x00 delimiter."""
    spec = spec_for(name)
    if not 0 <= seq <= 0xFF or not 0 <= flags <= 0xFF:
        raise CodecError(f"{name}: seq and flags must be 0-255 (got {seq}, {flags})")
    body = bytes((spec.id, seq, flags)) + encode_payload(name, fields)
    body += crc16_xmodem(body).to_bytes(2, "little")
    return cobs.encode(body) + DELIMITER


@dataclass
class FrameError:
    """Something in the stream that was not a valid frame: kind is a FrameStats counter name."""

    offset: int
    kind: str
    detail: str = ""


@dataclass
class FrameStats:
    """Receive counters, as protocol/README.md defines them."""

    frames_ok: int = 0
    bad_crc: int = 0
    bad_cobs: int = 0
    oversize: int = 0
    truncated: int = 0
    unknown_id: int = 0
    bad_length: int = 0
    bad_flags: int = 0      # a reserved header flag bit was set: rejected like a bad CRC

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def errors(self) -> int:
        return self.bad_crc + self.bad_cobs + self.oversize + self.truncated + self.unknown_id + self.bad_length \
            + self.bad_flags


@dataclass
class DecodedFrame:
    offset: int
    message: Message


class FrameDecoder:
    """Incremental receiver: feed() it bytes, get decoded frames and errors in stream order."""

    def __init__(self, *, accept_reserved_flags: bool = False):
        """accept_reserved_flags decodes frames whose reserved flag bits are set (tools that inspect
        the codec's layout, e.g. the golden vectors at flags 255); a receiver rejects them."""
        self.accept_reserved_flags = accept_reserved_flags
        self.stats = FrameStats()
        self._buf = bytearray()
        self._start = 0          # stream offset of the first byte in _buf
        self._pos = 0            # stream offset of the next byte fed
        self._overflow = False   # dropping bytes until the next delimiter

    def feed(self, data: bytes) -> list[DecodedFrame | FrameError]:
        """Consume bytes; return the frames and errors completed by them, in stream order."""
        data = bytes(data)
        out: list[DecodedFrame | FrameError] = []
        i = 0
        while (j := data.find(0, i)) >= 0:
            self._append(data[i:j])
            self._pos += j - i + 1
            out.extend(self._finish())
            i = j + 1
        self._append(data[i:])
        self._pos += len(data) - i
        return out

    @property
    def pending_bytes(self) -> int:
        """Bytes received since the last delimiter (an unfinished frame)."""
        return len(self._buf)

    def _append(self, part) -> None:
        if self._overflow:
            return
        if not self._buf:
            self._start = self._pos
        if len(self._buf) + len(part) > g.MAX_ENCODED:
            self._overflow = True
            self._buf.clear()
            return
        self._buf += part

    def _finish(self) -> list[DecodedFrame | FrameError]:
        if self._overflow:
            self._overflow = False
            self.stats.oversize += 1
            return [FrameError(self._start, "oversize", f"longer than {g.MAX_ENCODED} bytes")]
        if not self._buf:
            return []  # an empty frame is padding or a resync delimiter, not an error
        raw, start = bytes(self._buf), self._start
        self._buf.clear()
        return [self.decode_one(raw, start)]

    def decode_one(self, raw: bytes, offset: int = 0) -> DecodedFrame | FrameError:
        """Decode one COBS-encoded frame without its delimiter."""
        try:
            body = cobs.decode(raw)
        except cobs.DecodeError as exc:
            self.stats.bad_cobs += 1
            return FrameError(offset, "bad_cobs", str(exc))
        if len(body) < g.HEADER_SIZE + g.CRC_SIZE:
            self.stats.truncated += 1
            return FrameError(offset, "truncated", f"{len(body)} bytes")
        if crc16_xmodem(body[:-2]) != int.from_bytes(body[-2:], "little"):
            self.stats.bad_crc += 1
            return FrameError(offset, "bad_crc")
        msg_id, seq, flags = body[0], body[1], body[2]
        if flags & ~KNOWN_FLAGS and not self.accept_reserved_flags:
            # Reserved bits are always 0: a frame with one set is corrupted even when its CRC-16 matches.
            self.stats.bad_flags += 1
            return FrameError(offset, "bad_flags", f"flags 0x{flags:02X} seq {seq}")
        spec = g.MESSAGES_BY_ID.get(msg_id)
        if spec is None:
            self.stats.unknown_id += 1
            return FrameError(offset, "unknown_id", f"0x{msg_id:02X} seq {seq}")
        try:
            fields = decode_payload(spec, body[g.HEADER_SIZE:-2])
        except CodecError as exc:
            self.stats.bad_length += 1
            return FrameError(offset, "bad_length", str(exc))
        self.stats.frames_ok += 1
        return DecodedFrame(offset, Message(spec.name, fields, seq, flags))
