"""The C core agrees with the Python reference (host/gripsense/slip) on 10,000 generated traces, bit for bit."""

import json
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripsense.firmware_sim.native import NativeCore
from gripsense.firmware_sim.replay import Trace, run_native, run_reference
from gripsense.protocol import generated as g
from gripsense.slip.grip import DEFAULT_CONFIG, config_valid

from firmware_testlib import SCENARIOS, expected_of, generated_commands, generated_rows


@pytest.fixture(scope="module")
def native():
    with NativeCore() as n:
        yield n


traces = st.builds(
    lambda seed, n, ncmd, cfg: (seed, n, ncmd, cfg),
    st.integers(0, 2**32 - 1), st.integers(8, 90), st.integers(0, 6),
    st.fixed_dictionaries({
        "correlation_window": st.sampled_from([4, 5, 7, 8, 16]),
        "contact_threshold_mn": st.sampled_from([50, 400, 2000]),
        "slip_threshold_micro": st.sampled_from([1, 500, 5000, 100000]),
        "holdoff_after_compensation_ms": st.sampled_from([0, 3, 20]),
        "ignore_after_lift": st.sampled_from([0, 1, 3]),
        "max_compensations": st.sampled_from([0, 1, 3, 8]),
        "max_servo_angle_cdeg": st.sampled_from([300, 2000, 12000]),
        "max_grip_force_mn": st.sampled_from([500, 8000, 80000]),
        "closing_speed_cdeg_per_s": st.sampled_from([3000, 36000]),
        "compensation_step_cdeg": st.sampled_from([50, 500, 2000]),
        "host_timeout_ms": st.sampled_from([100, 2000]),
        "telemetry_rate_hz": st.sampled_from([0, 100, 500]),
        "open_angle_cdeg": st.sampled_from([0, 100]),
    }).filter(lambda cfg: config_valid({**DEFAULT_CONFIG, **cfg})),   # a conflicting config is never in effect
)


@settings(max_examples=10_000, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(traces)
def test_c_core_agrees_with_reference(native, spec):
    seed, n, ncmd, cfg = spec
    trace = Trace(adc=generated_rows(seed, n), commands=generated_commands(seed, n, ncmd), config=cfg,
                  pressure_sensor=bool(seed & 1))
    ref = run_reference(trace)
    nat = run_native(native, trace)
    for key in ("replies", "events", "determinants", "servo", "states", "telemetry", "final"):
        assert nat[key] == ref[key], f"{key} differs for seed {seed}"


def test_generated_traces_reach_every_decision(native):
    """The trace generator is not idle: over a fixed sample it produces slips, compensations, limits, faults."""
    kinds, states = set(), set()
    for seed in range(300):
        trace = Trace(adc=generated_rows(seed, 90), commands=generated_commands(seed, 90, 4),
                      config={"correlation_window": 4, "slip_threshold_micro": 500, "contact_threshold_mn": 50,
                              "max_compensations": seed % 3, "holdoff_after_compensation_ms": 3})
        out = run_native(native, trace)
        kinds |= {e["kind"] for e in out["events"]}
        states |= {s for _, s in out["states"]}
    assert {"contact", "slip_detected", "compensation_applied", "limit_reached", "fault", "lifted",
            "released"} <= kinds
    assert {"closing", "holding", "compensating", "opening", "fault"} <= states


# -- the firmware's own defaults ---------------------------------------------------------------------
# run_native sends only the parameters a trace names, so with an empty config the C core decides on the
# defaults compiled into it (gs_protocol.h) and the reference on protocol/gripsense.toml's: a default that
# differs between the two, even by one, must show in what they decide.

KEYS = ("replies", "events", "determinants", "servo", "states", "telemetry", "final")
GRIP_CLOSE = [{"t": 0, "name": "grip_close", "fields": {}}]


def _decisions(out: dict) -> tuple:
    return tuple(repr(out[k]) for k in ("events", "servo", "states", "final"))


def _noisy_hold(seed: int, n: int, noise: int) -> list[list[int]]:
    """A held pattern with uniform noise: the determinants scatter around the noise's level."""
    rng = random.Random(seed)
    pattern = [rng.randint(300, 900) for _ in range(8)]
    return [[min(1023, max(0, a + rng.randint(-noise, noise))) for a in pattern] + [512] for _ in range(n)]


def _sustained_slip(n: int) -> list[list[int]]:
    from gripsense.emulator.scenarios import _shift_pattern
    return [_shift_pattern(t, 100) for t in range(n)]


def _step_to(row: list[int], at: int = 20, n: int = 120) -> list[list[int]]:
    """Nothing on the sensors (atmospheric pressure), then `row` from sample `at` on."""
    return [[0] * 8 + [921]] * at + [row] * (n - at)


# Exact counts of the default calibration and the pressure sensor (host/gripsense/slip): 180 counts are
# 366 mN; seven sensors at 602 (2444 mN) and one at 640 (2892 mN) sum to 20,000 mN; 410 counts are -62,475 Pa.
CONTACT_AT_180_MN = 366
SEAL_AT_410_PA = -62475

# Each case: a trace, the config it sends (only what the case needs: the rest are the firmware's own
# defaults), the parameter whose boundary it sits on, and values one either side that must change the
# reference's decisions (so the case cannot go blind when the detector or the calibration changes).
# Window 61: the determinant is (61 a + (9 a >> 8)) // N, which at the default N = 8 moves in steps
# of 7-8 millionths (4997, 5004), so a threshold of 4999, 5000 or 5001 decides alike there; at N = 61
# every integer is reachable. The seeds were found by searching _noisy_hold for a first determinant
# at or above the threshold that equals it (again when the windows began to overlap, and at hop 1). Window 4 divides the 1500 ms hold-off, so a determinant
# falls on the very sample the hold-off ends (at N = 8 none does).
BOUNDARY_CASES = {
    "real_holdoff_sustained_slip": (lambda: _sustained_slip(4000), {}, "holdoff_after_compensation_ms", (1499, 1501)),
    "real_holdoff_ends_on_a_determinant": (lambda: _sustained_slip(3400), {"correlation_window": 4},
                                           "holdoff_after_compensation_ms", (1499, 1501)),
    "determinant_equal_to_threshold": (lambda: _noisy_hold(907, 254, 38), {"correlation_window": 61},
                                       "slip_threshold_micro", (4999,)),
    "determinant_one_over_threshold": (lambda: _noisy_hold(25, 254, 38), {"correlation_window": 61},
                                       "slip_threshold_micro", (5001,)),
    "force_equal_to_contact_threshold": (lambda: _step_to([180] + [0] * 7 + [921]),
                                         {"contact_threshold_mn": CONTACT_AT_180_MN}, "contact_threshold_mn",
                                         (CONTACT_AT_180_MN + 1,)),
    "total_force_equal_to_force_limit": (lambda: _step_to([602] * 7 + [640, 921]), {"contact_threshold_mn": 5000},
                                         "max_grip_force_mn", (20001,)),
    "closing_ramp_on_defaults": (lambda: _step_to([0] * 8 + [921], n=1100), {}, "closing_speed_cdeg_per_s",
                                 (2999, 3001)),
    "pressure_equal_to_seal_threshold": (lambda: _step_to([0] * 8 + [410]),
                                         {"vacuum_seal_threshold_pa": SEAL_AT_410_PA}, "vacuum_seal_threshold_pa",
                                         (SEAL_AT_410_PA - 1,)),
}


@pytest.mark.parametrize("case", BOUNDARY_CASES, ids=str)
def test_c_core_agrees_with_reference_on_a_decision_boundary(native, case):
    make_rows, config, param, neighbours = BOUNDARY_CASES[case]
    trace = Trace(adc=make_rows(), commands=GRIP_CLOSE, config=config)
    ref = run_reference(trace)
    for value in neighbours:   # the trace sits on this boundary
        moved = run_reference(Trace(adc=trace.adc, commands=GRIP_CLOSE, config={**config, param: value}))
        assert _decisions(moved) != _decisions(ref), f"{case} no longer depends on {param} = {value}"
    nat = run_native(native, trace)
    for key in KEYS:
        assert nat[key] == ref[key], f"{key} differs at the boundary ({case})"


def test_real_holdoff_compensates_every_one_and_a_half_seconds(native):
    """On the defaults a sustained slip is compensated, then ignored for the paper's 1.5 s, then again."""
    out = run_native(native, Trace(adc=_sustained_slip(4000), commands=GRIP_CLOSE))
    comps = [e["t"] for e in out["events"] if e["kind"] == "compensation_applied"]
    # the next one within two windows: the synthetic slip's 64-sample cycle puts its determinants below
    # the threshold for a few samples right after the first hold-off
    assert len(comps) == 3 and all(1500 <= b - a < 1500 + 2 * 8 for a, b in zip(comps, comps[1:]))


def test_every_default_the_core_reports_is_the_protocol_definitions(unlocked):
    """config_get on a blank EEPROM answers each parameter's default from protocol/gripsense.toml."""
    for seq, spec in enumerate(g.CONFIG_PARAMS.values(), 2):
        (reply,) = unlocked.send("config_get", seq, param=spec.id)
        assert (reply.name, reply["value"]) == ("config_value", spec.default), spec.name


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_scenario_replays_on_the_firmware_defaults(native, path):
    """Each scenario vector with only its non-default parameters sent: the rest come from the C core's own
    defaults (the plain scenario replay sends every parameter, so it cannot see a wrong compiled default)."""
    sc = json.loads(path.read_text())
    trace = Trace.from_scenario(sc)
    trace.config = {k: v for k, v in trace.config.items() if v != DEFAULT_CONFIG[k]}
    got, want = run_native(native, trace), expected_of(sc)
    for key in ("replies", "events", "determinants", "states", "final"):
        assert got[key] == want[key], key
