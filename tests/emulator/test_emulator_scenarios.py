"""The scenario vectors the C core replays: each is current and replays to its expected outputs."""

import json
from pathlib import Path

import pytest

from gripsense.emulator import scenarios as sc
from gripsense.protocol import generated as g

VECTORS = Path(__file__).resolve().parents[1] / "vectors" / "scenarios"
FILES = sorted(VECTORS.glob("*.json"))


def test_every_scenario_has_a_vector():
    assert sorted(p.stem for p in FILES) == sorted(s.name for s in sc.scenarios())


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_vector_replays_to_its_expected_outputs(path):
    vector = json.loads(path.read_text())
    assert vector["format"] == sc.FORMAT and vector["schema_hash"] == f"{g.SCHEMA_HASH:08x}"
    assert all(len(row) == 9 and all(0 <= a <= 1023 for a in row) for row in vector["adc"])
    assert sc.replay(vector) == vector["expected"]


@pytest.mark.parametrize("scenario", sc.scenarios(), ids=lambda s: s.name)
def test_vector_file_is_current(scenario):
    """Regenerating gives the committed file: byte for byte for the integer-only synthetic scenarios;
    for physics-driven ones the same sequence of decisions (NumPy's float kernels differ in the last
    bit between CPUs, which may flip an ADC count, so only the integer replay above is exact)."""
    stored = (VECTORS / f"{scenario.name}.json").read_text()
    fresh = sc.record(scenario)
    hint = "regenerate with: gripsense emulate --write-scenarios tests/vectors/scenarios"
    if scenario.object is None:
        assert sc.dump(fresh) == stored, hint
    else:
        kinds = lambda v: [e["kind"] for e in v["expected"]["events"]]
        assert kinds(fresh) == kinds(json.loads(stored)), hint


def test_scenarios_cover_every_decision():
    kinds, statuses, states = set(), set(), set()
    for path in FILES:
        exp = json.loads(path.read_text())["expected"]
        kinds |= {e["kind"] for e in exp["events"]}
        statuses |= {r.get("status") for r in exp["replies"]}
        states |= {s for _, s in exp["states"]}
    assert kinds >= {"boot", "contact", "slip_detected", "compensation_applied", "limit_reached", "host_lost",
                     "fault", "vacuum_sealed", "vacuum_leak", "lifted", "released"}
    assert statuses >= {None, "bad_value", "bad_state", "unknown_param"}
    assert states >= {"closing", "holding", "compensating", "opening", "open", "fault"}
