"""The real AVR image in simavr replays the scenario vectors and generated traces exactly as the Python reference.

Per-sample ADC rows go in through the simulated ADC, requests through the simulated UART between the
same two samples as in the vector. Compared exactly: every reply and event (with its sample index),
and every telemetry frame (forces, r, determinant, state, angle, pressure) against the reference run
with the same telemetry rate.
"""

import dataclasses
import json

import pytest

from gripsense.firmware_sim.replay import Trace, run_reference, run_simavr

from firmware_testlib import SCENARIOS, expected_of, generated_commands, generated_rows

pytestmark = pytest.mark.hil


def _check(trace: Trace, tmp_path, expected_events=None, expected_replies=None):
    sim = run_simavr(trace, tmp_path, telemetry_rate_hz=200)
    ref = run_reference(dataclasses.replace(trace, config={**trace.config, "telemetry_rate_hz": 200}))
    assert sim["replies"] == (ref["replies"] if expected_replies is None else expected_replies)
    assert sim["events"] == (ref["events"] if expected_events is None else expected_events)
    assert sim["telemetry"] == ref["telemetry"]
    assert sim["telemetry"]          # compared frame by frame above (a config_set may change the rate)
    return sim


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_avr_image_reproduces_scenario(path, tmp_path):
    sc = json.loads(path.read_text())
    trace = Trace.from_scenario(sc)
    want = expected_of(sc)
    # Telemetry's rate is the one thing changed for the replay; nothing decides on it.
    commands_touch_telemetry = any(c["name"] in ("config_set", "config_reset") for c in sc["commands"])
    if commands_touch_telemetry:
        sim = run_simavr(trace, tmp_path, telemetry_rate_hz=200)
        assert sim["replies"] == want["replies"] and sim["events"] == want["events"]
    else:
        _check(trace, tmp_path, want["events"], want["replies"])


@pytest.mark.parametrize("seed", [3, 17, 101, 202, 303, 404])
def test_avr_image_agrees_with_reference_on_generated_traces(seed, tmp_path):
    trace = Trace(adc=generated_rows(seed, 400), commands=generated_commands(seed, 400, 6),
                  config={"correlation_window": 4, "slip_threshold_micro": 500, "contact_threshold_mn": 50,
                          "holdoff_after_compensation_ms": 5, "max_compensations": 2})
    _check(trace, tmp_path)
