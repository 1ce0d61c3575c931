"""Issue 13 section 3: the link's bookkeeping is exact (flags memory, reserved flag bits, loss counts)."""

import gc
import json
import tracemalloc

from gripsense.protocol import generated as g
from gripsense.protocol.codec import fields_to_json
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame

from scripted_peer import identify_fields


def _identify_frame(build_options: int) -> bytes:
    return encode_frame("identify_response", dict(identify_fields(), build_options=build_options), 1,
                        int(g.FrameFlag.REPLY))


def test_decoding_distinct_build_options_keeps_memory_flat():
    # Every frame carries a new combination of bits (unknown high bits + simulated). Python's IntFlag
    # made and cached a pseudo-member for each: about 7.9 MB per 20k frames, 80 MB per 200k.
    frames = [_identify_frame((i << 4) | int(g.BuildOption.SIMULATED)) for i in range(1, 20_011)]
    decoder = FrameDecoder()
    for f in frames[:10]:
        decoder.feed(f)
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for f in frames[10:]:
            decoder.feed(f)
        gc.collect()
        growth = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert decoder.stats.frames_ok == 20_010
    assert growth < 100_000, f"memory grew by {growth} bytes over 20k distinct build_options"


def test_decoded_build_options_keep_the_interface_callers_use():
    opts = int(g.BuildOption.SIMULATED | g.BuildOption.WATCHDOG) | 0x100  # one bit no build names
    [item] = FrameDecoder().feed(_identify_frame(opts))
    assert isinstance(item, DecodedFrame)
    v = item.message["build_options"]
    assert v == opts and int(v) == opts and isinstance(v, int)
    assert g.BuildOption.SIMULATED in v and g.BuildOption.WATCHDOG in v and g.BuildOption.DEBUG_LOG not in v
    assert "simulated" in v and "pressure_sensor" not in v
    assert list(v) == [g.BuildOption.WATCHDOG, g.BuildOption.SIMULATED]
    assert g.BuildOption.SIMULATED in g.BuildOption(v)  # tests/firmware build an IntFlag from it
    assert fields_to_json(item.message.fields)["build_options"] == ["watchdog", "simulated"]
    assert json.loads(json.dumps(item.message.fields))["build_options"] == opts
    # and it encodes back to the same frame
    assert encode_frame("identify_response", item.message.fields, 1, int(g.FrameFlag.REPLY)) == _identify_frame(opts)


def test_frames_with_reserved_flag_bits_are_rejected_and_counted():
    d = FrameDecoder()
    good = encode_frame("heartbeat", {}, 7, int(g.FrameFlag.RETRANSMIT))
    reserved = [encode_frame("heartbeat", {}, 7, 1 << bit) for bit in range(2, 8)] \
        + [encode_frame("ack", {}, 9, int(g.FrameFlag.REPLY) | 0x80)]
    out = d.feed(good + b"".join(reserved) + good)
    assert [type(x).__name__ for x in out] == ["DecodedFrame"] + ["FrameError"] * 7 + ["DecodedFrame"]
    assert all(x.kind == "bad_flags" for x in out[1:-1])  # CRC, COBS and length are all valid
    assert d.stats.bad_flags == 7 and d.stats.errors == 7 and d.stats.frames_ok == 2 and d.stats.bad_crc == 0


def test_the_link_does_not_take_a_reply_with_reserved_flags():
    from scripted_peer import FirmwareScript, ScriptedLoop, reply_frame
    from gripsense.protocol.link import GripperLink

    sent = []

    class Corrupting(FirmwareScript):
        def __call__(self, request):
            frames = super().__call__(request)
            if request.name == "heartbeat" and not sent:
                sent.append(1)  # first try: the reply's flags byte took a hit the CRC did not catch
                return [encode_frame("ack", {}, request.seq, int(g.FrameFlag.REPLY) | 0x40)]
            return frames

    with GripperLink(ScriptedLoop(Corrupting()), timeout_s=0.05) as link:
        link.port.inject(encode_frame("log", {"level": 1, "text": "bad"}, 3, 0x20))
        link.port.inject(encode_frame("log", {"level": 1, "text": "ok"}, 4, 0))
        assert link.messages.get(timeout=1)["text"] == "ok"
        link.heartbeat()
        s = link.stats
        assert s.bad_flags == 2 and s.retransmitted == 1 and s.duplicate_replies == 0


# ---------------------------------------------------------------- exact loss counting on the link

def _telemetry(time_ms: int) -> dict:
    return {"time_ms": time_ms, "force_mn": [100] * 8, "correlation_q15": 0, "slip_determinant_micro": 0,
            "state": 2, "servo_angle_cdeg": 4500, "vacuum_pressure_pa": 0}


def _event(time_ms: int, index: int) -> dict:
    return {"time_ms": time_ms, "event_index": index, "kind": int(g.EventKind.CONTACT), "detail": 0, "value": 1}


def _run(link, frames: list[bytes], delivered: int) -> list:
    """Feed the frames, then a marker log; return what subscribers got (the marker excluded)."""
    got = []
    link.subscribe(got.append)
    for f in frames:
        link.port.inject(f)
    link.port.inject(encode_frame("log", {"level": 1, "text": "end"}, 254, 0))
    msgs = []
    while not msgs or msgs[-1].name != "log":
        msgs.append(link.messages.get(timeout=2))
    assert len(msgs) - 1 == delivered == len(got) - 1
    return got[:-1]


def _link(**kw):
    from scripted_peer import FirmwareScript, ScriptedLoop
    from gripsense.protocol.link import GripperLink
    return GripperLink(ScriptedLoop(FirmwareScript()), timeout_s=0.05, **kw)


def test_a_duplicated_telemetry_frame_is_dropped_not_counted_as_255_lost():
    frames = [encode_frame("telemetry", _telemetry(10 * i), i) for i in range(5)]
    with _link() as link:
        got = _run(link, frames[:3] + [frames[2]] + frames[3:], delivered=5)  # frame seq 2 twice
        assert [m.seq for m in got] == [0, 1, 2, 3, 4]
        s = link.stats
        # seq 254 (the marker) after 4 counts 249 lost; nothing else
        assert s.duplicate_frames == 1 and s.frames_lost == 249, s


def test_a_duplicated_event_is_dropped_not_counted_as_65535_lost():
    with _link() as link:
        e1, e2 = encode_frame("event", _event(100, 7), 20), encode_frame("event", _event(200, 8), 21)
        got = _run(link, [e1, e1, e2], delivered=2)
        assert [m["event_index"] for m in got] == [7, 8]
        assert link.stats.events_lost == 0 and link.stats.duplicate_frames == 1


def test_a_3_s_outage_of_300_frames_counts_300_with_the_configured_rate():
    with _link() as link:
        link.config_set("telemetry_rate_hz", 100)  # the link learns the rate it set: 10 ms a frame
        seqs = list(range(10)) + [9 + 301]  # 300 frames lost, then the 301st after the last
        frames = [encode_frame("telemetry", _telemetry(5000 + 10 * n), n & 0xFF) for n in seqs]
        _run(link, frames, delivered=11)
        marker_gap = (254 - (310 & 0xFF) - 1) & 0xFF
        assert link.stats.frames_lost == 300 + marker_gap  # main counted 44 for the outage
        assert link.stats.duplicate_frames == 0


def test_long_gaps_are_sized_from_the_observed_telemetry_period():
    # No rate configured through the link: the time_ms step of adjacent frames (1 ms at 1000 Hz) sizes
    # a 1000-frame outage, and exactly 256 frames lost (same seq again, a later time stamp) is a loss.
    with _link() as link:
        ns = [0, 1, 2, 1003, 1004, 1004 + 256]
        frames = [encode_frame("telemetry", _telemetry(7 + n), n & 0xFF) for n in ns]
        frames.append(encode_frame("telemetry", _telemetry(7 + 1004 + 256 + 3001), (1004 + 256 + 1 + 3000) & 0xFF))
        got = _run(link, frames, delivered=7)
        assert len(got) == 7
        s = link.stats
        marker_gap = (254 - ((1004 + 256 + 1 + 3000) & 0xFF) - 1) & 0xFF
        assert s.frames_lost == 1000 + 255 + 3000 + marker_gap and s.duplicate_frames == 0, s


def test_an_event_after_a_long_silence_is_not_sized_from_an_observed_rate_only():
    # Telemetry may have been switched off by someone else: without a rate set or read through the
    # link, a late event's time stamp does not turn a short seq gap into hundreds of lost frames.
    with _link() as link:
        frames = [encode_frame("telemetry", _telemetry(10 * n), n) for n in range(3)]
        frames.append(encode_frame("event", _event(60_000, 1), 3))
        _run(link, frames, delivered=4)
        assert link.stats.frames_lost == (254 - 3 - 1)  # the marker's gap only


def test_telemetry_switched_off_through_the_link_sizes_nothing():
    with _link() as link:
        link.config_set("telemetry_rate_hz", 0)
        frames = [encode_frame("event", _event(1000, 1), 10), encode_frame("event", _event(90_000, 2), 12)]
        _run(link, frames, delivered=2)
        assert link.stats.frames_lost == 1 + (254 - 12 - 1)
