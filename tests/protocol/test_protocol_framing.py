"""The frame receiver against garbage and injected faults: it never raises and never invents a message."""

import random

from hypothesis import given, strategies as st
from cobs import cobs

from gripsense.protocol import generated as g
from gripsense.protocol.crc import crc16_xmodem
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, FrameError, encode_frame

from vectors import load_vectors

FRAMES = [(v, bytes.fromhex(v["frame_hex"])) for v in load_vectors()]


def decoded(items):
    return [(i.message.name, i.message.seq, i.message.flags, i.message.fields) for i in items
            if isinstance(i, DecodedFrame)]


def key(v):
    return (v["message"], v["seq"], v["flags"], v["fields"])


@given(st.binary(max_size=2000), st.integers(1, 64))
def test_arbitrary_bytes_never_raise(data, chunk):
    d = FrameDecoder()
    for i in range(0, len(data), chunk):
        for item in d.feed(data[i:i + chunk]):
            assert isinstance(item, (DecodedFrame, FrameError))


@given(st.binary(max_size=500), st.lists(st.sampled_from(FRAMES), min_size=1, max_size=5), st.integers(1, 50))
def test_frames_after_garbage_and_a_delimiter_are_all_recovered(garbage, frames, chunk):
    stream = garbage + b"\x00" + b"".join(f for _, f in frames)
    d = FrameDecoder(accept_reserved_flags=True)  # the boundary vectors set every flag bit
    out = []
    for i in range(0, len(stream), chunk):
        out += d.feed(stream[i:i + chunk])
    got = decoded(out)
    assert got[-len(frames):] == [key(v) for v, _ in frames]


@given(st.lists(st.sampled_from(FRAMES), min_size=1, max_size=8), st.integers(0, 2 ** 32 - 1))
def test_injected_faults_never_produce_a_message_that_was_not_sent(frames, seed):
    rng = random.Random(seed)
    stream = bytearray()
    for _, f in frames:
        f = bytearray(f)
        fault = rng.choice(["none", "flip", "drop", "dup", "truncate", "insert"])
        if fault == "flip":
            i = rng.randrange(len(f) - 1)
            f[i] ^= 1 << rng.randrange(8)
        elif fault == "drop":
            del f[rng.randrange(len(f) - 1)]
        elif fault == "dup":
            f = f + f
        elif fault == "truncate":
            f = f[:rng.randrange(1, len(f))]
        elif fault == "insert":
            f.insert(rng.randrange(len(f)), rng.randrange(256))
        stream += f
    sent = [key(v) for v, _ in frames]
    for name, seq, flags, fields in decoded(FrameDecoder().feed(bytes(stream))):
        assert (name, seq, flags, fields) in sent


def test_each_error_kind_is_counted():
    good = encode_frame("heartbeat", {}, 5)
    body = cobs.decode(good[:-1])
    bad_crc = cobs.encode(body[:-1] + bytes([body[-1] ^ 0xFF])) + b"\x00"
    unknown = bytes((0x7F, 1, 0))
    unknown = cobs.encode(unknown + crc16_xmodem(unknown).to_bytes(2, "little")) + b"\x00"
    wrong_len = bytes((g.MESSAGES["config_set"].id, 1, 0, 9))
    wrong_len = cobs.encode(wrong_len + crc16_xmodem(wrong_len).to_bytes(2, "little")) + b"\x00"
    stream = (b"\x05\x01\x00" + bad_crc + cobs.encode(b"\x01\x02") + b"\x00" + b"\x01" * (g.MAX_ENCODED + 5)
              + b"\x00" + unknown + wrong_len + b"\x00\x00" + good)
    d = FrameDecoder()
    items = d.feed(stream)
    kinds = [i.kind for i in items if isinstance(i, FrameError)]
    assert kinds == ["bad_cobs", "bad_crc", "truncated", "oversize", "unknown_id", "bad_length"]
    assert decoded(items) == [("heartbeat", 5, 0, {})]
    s = d.stats
    assert (s.frames_ok, s.bad_crc, s.bad_cobs, s.oversize, s.truncated, s.unknown_id, s.bad_length) == (1, 1, 1, 1, 1, 1, 1)


def test_error_offsets_point_into_the_stream():
    good = encode_frame("heartbeat", {}, 1)
    items = FrameDecoder().feed(b"\x02\x00" + good)
    assert items[0].offset == 0 and items[1].offset == 2


def test_a_frame_exactly_at_the_size_limit_is_accepted_and_one_byte_more_is_not():
    longest = encode_frame("log", {"level": 1, "text": "z" * 100}, 1)
    assert len(longest) - 1 <= g.MAX_ENCODED
    assert decoded(FrameDecoder().feed(longest))
    over = b"\x01" * (g.MAX_ENCODED + 1) + b"\x00"
    [err] = FrameDecoder().feed(over)
    assert err.kind == "oversize"
