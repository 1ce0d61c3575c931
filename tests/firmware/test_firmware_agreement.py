"""The C core agrees with the Python reference (host/gripsense/slip) on 10,000 generated traces, bit for bit."""

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pytest

from gripsense.firmware_sim.native import NativeCore
from gripsense.firmware_sim.replay import Trace, run_native, run_reference
from gripsense.protocol import generated as g

COMMANDS = ["grip_close", "grip_close", "grip_lift", "grip_lift", "grip_open", "grip_hold", "servo_raw",
            "config_set", "heartbeat", "config_reset", "fsr_calibration_set", "config_get"]


@pytest.fixture(scope="module")
def native():
    with NativeCore() as n:
        yield n


def _rows(seed: int, n: int) -> list[list[int]]:
    """ADC rows in segments: a pattern held with noise, scaled, shifted across sensors, dropped, saturated."""
    rng = random.Random(seed)
    rows = []
    pattern = [rng.randint(0, 900) for _ in range(8)]
    pressure = rng.choice([rng.randint(0, 1023), 900, 100, 300])
    while len(rows) < n:
        kind = rng.choice(["hold", "hold", "scale", "shift", "ramp", "zero", "equal", "saturate", "new"])
        length = rng.randint(1, 30)
        noise = rng.choice([0, 0, 2, 10, 60])
        for k in range(length):
            if kind == "scale":
                f = 1 + k / 20
                base = [int(p * f) for p in pattern]
            elif kind == "shift":
                base = pattern[k % 8:] + pattern[:k % 8]
            elif kind == "ramp":
                base = [p + 5 * k for p in pattern]
            elif kind == "zero":
                base = [0] * 8
            elif kind == "equal":
                base = [pattern[0]] * 8
            elif kind == "saturate":
                base = [1023 if i == k % 8 and k % 5 == 0 else p for i, p in enumerate(pattern)]
            else:
                base = pattern
            row = [min(1023, max(0, b + rng.randint(-noise, noise))) for b in base]
            pressure = min(1023, max(0, pressure + rng.randint(-40, 40)))
            rows.append(row + [pressure])
        if kind == "new":
            pattern = [rng.randint(0, 900) for _ in range(8)]
    return rows[:n]


def _commands(seed: int, n: int, count: int) -> list[dict]:
    rng = random.Random(seed ^ 0x5A5A)
    out = []
    for _ in range(count):
        name = rng.choice(COMMANDS)
        t = rng.randrange(n)
        fields: dict = {}
        if name == "servo_raw":
            fields = {"pulse_us": rng.choice([rng.randint(400, 2600), 500, 2500, 1500])}
        elif name == "config_set":
            spec = rng.choice(list(g.CONFIG_PARAMS.values()))
            value = rng.choice([spec.min, spec.max, spec.default, spec.min - 1, spec.max + 1,
                                rng.randint(spec.min, spec.max)])
            fields = {"param": rng.choice([spec.id, spec.id, 0, 99]), "value": value}
        elif name == "config_get":
            fields = {"param": rng.choice([1, 7, 15, 0, 200])}
        elif name == "fsr_calibration_set":
            knots = sorted(rng.sample(range(0, 1024), 16))
            force = sorted(rng.randint(0, 65535) for _ in range(16))
            if rng.random() < 0.3:
                force.reverse()
            fields = {"channel": rng.choice([0, 3, 7, 8]), "adc_counts": knots, "force_mn": force}
        out.append({"t": t, "name": name, "fields": fields})
    out.sort(key=lambda c: c["t"])
    if out and rng.random() < 0.8:
        out.insert(0, {"t": 0, "name": "grip_close", "fields": {}})
    return out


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
    }),
)


@settings(max_examples=10_000, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(traces)
def test_c_core_agrees_with_reference(native, spec):
    seed, n, ncmd, cfg = spec
    trace = Trace(adc=_rows(seed, n), commands=_commands(seed, n, ncmd), config=cfg,
                  pressure_sensor=bool(seed & 1))
    ref = run_reference(trace)
    nat = run_native(native, trace)
    for key in ("replies", "events", "determinants", "servo", "states", "telemetry", "final"):
        assert nat[key] == ref[key], f"{key} differs for seed {seed}"


def test_generated_traces_reach_every_decision(native):
    """The trace generator is not idle: over a fixed sample it produces slips, compensations, limits, faults."""
    kinds, states = set(), set()
    for seed in range(300):
        trace = Trace(adc=_rows(seed, 90), commands=_commands(seed, 90, 4),
                      config={"correlation_window": 4, "slip_threshold_micro": 500, "contact_threshold_mn": 50,
                              "max_compensations": seed % 3, "holdoff_after_compensation_ms": 3})
        out = run_native(native, trace)
        kinds |= {e["kind"] for e in out["events"]}
        states |= {s for _, s in out["states"]}
    assert {"contact", "slip_detected", "compensation_applied", "limit_reached", "fault", "lifted",
            "released"} <= kinds
    assert {"closing", "holding", "compensating", "opening", "fault"} <= states
