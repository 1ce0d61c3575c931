"""The C core against the golden protocol vectors, byte for byte: codec, framing and the receiver."""

import pytest

from gripsense.protocol import generated as g
from gripsense.protocol.codec import encode_payload

from firmware_testlib import load_vectors

VECTORS = load_vectors()


def test_vectors_present():
    files = {v["file"] for v in VECTORS}
    assert {"messages.json", "enums.json", "boundaries.json"} <= files
    assert {v["message"] for v in VECTORS} == set(g.MESSAGES)


@pytest.fixture(scope="module")
def native():
    from gripsense.firmware_sim.native import NativeCore
    with NativeCore() as n:
        yield n


def _payload(v) -> bytes:
    return encode_payload(v["message"], v["fields"])


@pytest.mark.parametrize("v", VECTORS, ids=lambda v: f"{v['file']}:{v['name']}")
def test_c_frame_encoder_matches_vector(native, v):
    spec = g.MESSAGES[v["message"]]
    (line,) = native.cmd(f"frame {spec.id} {v['seq']} {v['flags']} {_payload(v).hex()}")
    assert line == "frame " + v["frame_hex"]


@pytest.mark.parametrize("v", VECTORS, ids=lambda v: f"{v['file']}:{v['name']}")
def test_c_codec_round_trips_vector_payload(native, v):
    spec = g.MESSAGES[v["message"]]
    payload = _payload(v)
    assert native.one(f"codec {spec.id} {payload.hex()}") == ["codec", "ok", payload.hex()][:3 if payload else 2]


@pytest.mark.parametrize("v", VECTORS, ids=lambda v: f"{v['file']}:{v['name']}")
def test_c_cobs_decodes_vector_frame(native, v):
    spec = g.MESSAGES[v["message"]]
    wire = bytes.fromhex(v["frame_hex"])
    body = bytes((spec.id, v["seq"], v["flags"])) + _payload(v)
    crc = native.one(f"crc {body.hex()}")[1]
    assert int(crc, 16) == int.from_bytes(wire and _decoded(wire)[-2:], "little")
    assert native.one(f"cobs_decode {wire[:-1].hex()}") == ["cobs", _decoded(wire).hex(), "0"]
    assert native.one(f"cobs_encode {_decoded(wire).hex()}") == ["cobs", wire[:-1].hex(), "0"]


def _decoded(wire: bytes) -> bytes:
    from cobs import cobs
    return cobs.decode(wire[:-1])


def test_c_codec_rejects_wrong_lengths(native):
    for name, spec in g.MESSAGES.items():
        fixed = spec.fixed_size
        assert native.one(f"codec {spec.id} {'00' * (fixed + (1 if fixed == spec.max_size else spec.max_size - fixed + 1))}") \
            == ["codec", "err", "-1"], name
        if fixed:
            assert native.one(f"codec {spec.id} {'00' * (fixed - 1)}") == ["codec", "err", "-1"], name
    assert native.one("codec 127 ") == ["codec", "err", "-2"]
