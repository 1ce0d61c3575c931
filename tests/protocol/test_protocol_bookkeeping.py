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
