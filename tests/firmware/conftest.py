"""Fixtures for the firmware tests: the native core process and the golden protocol vectors."""

import json
from pathlib import Path

import pytest

from gripsense.firmware_sim.native import NativeCore
from gripsense.protocol import generated as g

VECTORS_DIR = Path(__file__).resolve().parents[2] / "protocol" / "vectors"


def load_vectors() -> list[dict]:
    vectors = []
    for path in sorted(VECTORS_DIR.glob("*.json")):
        for v in json.loads(path.read_text()):
            v["file"] = path.name
            vectors.append(v)
    return vectors


@pytest.fixture
def core():
    """A freshly booted native core (blank EEPROM), not yet unlocked."""
    with NativeCore() as n:
        msgs = n.boot()
        assert [m.name for m in msgs] == ["event"]
        yield n


@pytest.fixture
def unlocked(core):
    """A native core after a matching identify (seq 1)."""
    (reply,) = core.send("identify_request", 1, schema_hash=g.SCHEMA_HASH)
    assert reply.name == "identify_response"
    return core
