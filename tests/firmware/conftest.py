"""Fixtures for the firmware tests: a freshly booted native core, locked and unlocked."""

import pytest

from gripsense.firmware_sim.native import NativeCore
from gripsense.protocol import generated as g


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
