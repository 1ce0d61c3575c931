"""Decoding a raw byte capture of the serial line into one JSON-ready record per frame or error."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from gripsense.protocol.codec import fields_to_json
from gripsense.protocol.framing import DecodedFrame, FrameDecoder


def decode_capture(chunks: Iterable[bytes]) -> Iterator[dict]:
    """Yield {"offset", "message", "seq", "flags", "fields"} or {"offset", "error", "detail"} records,
    then a final {"summary": {...}} record. Never raises on garbage."""
    decoder = FrameDecoder()
    total = 0
    for chunk in chunks:
        total += len(chunk)
        for item in decoder.feed(chunk):
            if isinstance(item, DecodedFrame):
                m = item.message
                yield {"offset": item.offset, "message": m.name, "seq": m.seq, "flags": m.flags,
                       "fields": fields_to_json(m.fields)}
            else:
                yield {"offset": item.offset, "error": item.kind, "detail": item.detail}
    pending = decoder.pending_bytes
    summary = {"bytes": total, **decoder.stats.to_dict(), "errors": decoder.stats.errors,
               "trailing_bytes": pending}
    yield {"summary": summary}
