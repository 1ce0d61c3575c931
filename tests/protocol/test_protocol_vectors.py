"""The golden vectors, both directions, and cross-checks against libraries this project did not write."""

import pytest
from cobs import cobs

from gripsense.protocol import generated as g
from gripsense.protocol.crc import CHECK_VALUE, crc16_xmodem
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame

from vectors import load_vectors

VECTORS = load_vectors()


def crc16_xmodem_bitwise(data: bytes) -> int:
    """CRC-16/XMODEM straight from its catalogue definition (poly 0x1021, MSB first, init 0)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_check_value_is_the_catalogue_one():
    assert crc16_xmodem(b"123456789") == CHECK_VALUE == 0x31C3
    assert crc16_xmodem_bitwise(b"123456789") == 0x31C3


@pytest.mark.parametrize("v", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vector_encodes_exactly(v):
    assert encode_frame(v["message"], v["fields"], v["seq"], v["flags"]).hex() == v["frame_hex"]


@pytest.mark.parametrize("v", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vector_decodes_exactly(v):
    frame = bytes.fromhex(v["frame_hex"])
    assert frame.endswith(b"\x00") and frame.count(0) == 1
    [item] = FrameDecoder(accept_reserved_flags=True).feed(frame)  # the layout, at flags 255 too
    assert isinstance(item, DecodedFrame)
    m = item.message
    assert (m.name, m.seq, m.flags) == (v["message"], v["seq"], v["flags"])
    assert {k: (list(x) if isinstance(x, list) else x) for k, x in m.fields.items()} == v["fields"]


@pytest.mark.parametrize("v", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vector_is_valid_cobs_with_catalogue_crc(v):
    body = cobs.decode(bytes.fromhex(v["frame_hex"])[:-1])
    assert body[0] == g.MESSAGES[v["message"]].id and body[1] == v["seq"] and body[2] == v["flags"]
    assert int.from_bytes(body[-2:], "little") == crc16_xmodem_bitwise(body[:-2])


def test_vectors_cover_every_message_and_enum_value():
    names = {v["message"] for v in VECTORS}
    assert names == set(g.MESSAGES)
    seen: dict[str, set] = {}
    for v in VECTORS:
        for f in g.MESSAGES[v["message"]].fields:
            if f.enum is not None:
                seen.setdefault(f.enum.__name__, set()).add(v["fields"][f.name])
    for name, enum in g.ENUMS.items():
        used = any(f.enum is enum for m in g.MESSAGES.values() for f in m.fields)
        if used:
            assert {int(x) for x in enum} <= seen[name], name


def test_vectors_include_the_longest_frame_and_zero_bytes():
    longest = max(len(v["frame_hex"]) // 2 for v in VECTORS)
    assert longest == max(3 + m.max_size + 2 for m in g.MESSAGES.values()) + 2  # + COBS byte + delimiter
    assert longest <= g.MAX_ENCODED + 1
    assert any(b"\x00" in cobs.decode(bytes.fromhex(v["frame_hex"])[:-1])[3:-2] for v in VECTORS)


def test_vectors_are_what_the_codec_writes(tmp_path):
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    r = subprocess.run([sys.executable, str(root / "tools" / "make-vectors"), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
