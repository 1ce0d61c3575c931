"""Round trips of every message through the Python codec, and its refusals."""

import pytest
from hypothesis import given, strategies as st

from gripsense.protocol import generated as g
from gripsense.protocol.codec import CodecError, decode_payload, encode_payload
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame

RANGES = {"B": (0, 0xFF), "b": (-0x80, 0x7F), "H": (0, 0xFFFF), "h": (-0x8000, 0x7FFF),
          "I": (0, 0xFFFFFFFF), "i": (-0x80000000, 0x7FFFFFFF)}


def field_strategy(f):
    if f.kind == "text":
        return st.text(max_size=f.count // 4)
    scalar = st.integers(*RANGES[f.code])
    return st.lists(scalar, min_size=f.count, max_size=f.count) if f.kind == "array" else scalar


@st.composite
def messages(draw):
    spec = draw(st.sampled_from(list(g.MESSAGES.values())))
    fields = {f.name: draw(field_strategy(f)) for f in spec.fields}
    return spec, fields, draw(st.integers(0, 255)), draw(st.integers(0, 255))


@given(messages())
def test_every_message_round_trips(case):
    spec, fields, seq, flags = case
    [item] = FrameDecoder(accept_reserved_flags=True).feed(encode_frame(spec.name, fields, seq, flags))
    assert isinstance(item, DecodedFrame)
    assert (item.message.name, item.message.seq, item.message.flags) == (spec.name, seq, flags)
    assert item.message.fields == fields


def test_enums_decode_to_their_names_and_unknown_values_survive():
    spec = g.MESSAGES["telemetry"]
    payload = encode_payload("telemetry", {"time_ms": 1, "force_mn": [0] * 8, "correlation_q15": 0,
                                           "slip_determinant_micro": 0, "state": 2, "servo_angle_cdeg": 0,
                                           "vacuum_pressure_pa": 0})
    assert decode_payload(spec, payload)["state"] is g.GripState.HOLDING
    unknown = bytearray(payload)
    unknown[spec.fixed_size - 7] = 200  # the state byte: a value a newer firmware might send
    assert decode_payload(spec, bytes(unknown))["state"] == 200


@pytest.mark.parametrize("fields, match", [
    ({"param": 1}, "missing"),
    ({"param": 1, "value": 5, "extra": 1}, "unknown"),
    ({"param": 256, "value": 5}, "outside"),
    ({"param": 1, "value": 2 ** 31}, "outside"),
    ({"param": 1, "value": 1.5}, "not an integer"),
    ({"param": "no_such", "value": 1}, "not a ConfigParam"),
])
def test_bad_fields_are_refused_with_the_field_named(fields, match):
    with pytest.raises(CodecError, match=match):
        encode_payload("config_set", fields)


def test_enum_names_are_accepted_when_encoding():
    assert encode_payload("config_get", {"param": "contact_threshold_mn"}) == bytes([1])


def test_text_longer_than_its_limit_is_refused():
    with pytest.raises(CodecError, match="at most 100"):
        encode_payload("log", {"level": 0, "text": "y" * 101})


def test_wrong_payload_length_is_a_codec_error():
    with pytest.raises(CodecError, match="expected 5"):
        decode_payload(g.MESSAGES["config_set"], b"\x01\x02")


def test_telemetry_converts_to_si_units():
    import math
    from gripsense.protocol.codec import Message
    from gripsense.protocol.units import TelemetrySample
    msg = Message("telemetry", {"time_ms": 1500, "force_mn": [400] * 8, "correlation_q15": -16384,
                                "slip_determinant_micro": 5000, "state": g.GripState.COMPENSATING,
                                "servo_angle_cdeg": 9000, "vacuum_pressure_pa": -60000})
    s = TelemetrySample.from_message(msg)
    assert s.t_s == 1.5 and s.forces_n == (0.4,) * 8 and s.correlation == -0.5
    assert s.slip_determinant == 0.005 and s.state == "compensating"
    assert math.isclose(s.servo_angle_rad, math.pi / 2) and s.vacuum_pressure_pa == -60000.0
