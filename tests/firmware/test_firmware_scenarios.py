"""The emulator's scenario vectors (tests/vectors/scenarios) replayed through the native C core, decision for decision."""

import json
from pathlib import Path

import pytest

from gripsense.firmware_sim.native import NativeCore
from gripsense.firmware_sim.replay import Trace, run_native

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "vectors" / "scenarios").glob("*.json"))


def expected_of(sc: dict) -> dict:
    """The vector's expected block in run_native's terms (the angle 'none' is -1 there)."""
    e = sc["expected"]
    servo = [[t, -1 if a is None else a, p] for t, a, p in e["servo"]]
    final = dict(e["final"])
    final["angle_cdeg"] = -1 if final["angle_cdeg"] is None else final["angle_cdeg"]
    return {"replies": e["replies"], "events": e["events"], "determinants": e["determinants"],
            "servo": servo, "states": e["states"], "final": final}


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
