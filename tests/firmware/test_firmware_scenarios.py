"""The emulator's scenario vectors (tests/vectors/scenarios) replayed through the native C core, decision for decision."""

import json

import pytest

from gripsense.firmware_sim.native import NativeCore
from gripsense.firmware_sim.replay import Trace, run_native

from firmware_testlib import SCENARIOS, expected_of



def test_scenarios_present():
    assert len(SCENARIOS) >= 10


@pytest.fixture(scope="module")
def native():
    with NativeCore() as n:
        yield n


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_native_core_reproduces_scenario(native, path):
    sc = json.loads(path.read_text())
    got = run_native(native, Trace.from_scenario(sc))
    want = expected_of(sc)
    for key in ("replies", "events", "determinants", "states", "final"):
        assert got[key] == want[key], key
    # servo: a change to a driven angle carries its pulse; "none" never comes back once driven
    assert [s for s in got["servo"] if s[1] >= 0] == [s for s in want["servo"] if s[1] >= 0]
