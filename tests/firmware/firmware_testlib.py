"""Shared helpers of the firmware tests: golden vectors, scenario vectors, generated ADC traces and commands."""

import json
import random
from pathlib import Path

from gripsense.protocol import generated as g

TESTS_DIR = Path(__file__).resolve().parents[1]
VECTORS_DIR = TESTS_DIR.parent / "protocol" / "vectors"
SCENARIOS = sorted((TESTS_DIR / "vectors" / "scenarios").glob("*.json"))

COMMANDS = ["grip_close", "grip_close", "grip_lift", "grip_lift", "grip_open", "grip_hold", "servo_raw",
            "config_set", "heartbeat", "config_reset", "fsr_calibration_set", "config_get"]


def load_vectors() -> list[dict]:
    vectors = []
    for path in sorted(VECTORS_DIR.glob("*.json")):
        for v in json.loads(path.read_text()):
            v["file"] = path.name
            vectors.append(v)
    return vectors


def expected_of(sc: dict) -> dict:
    """The vector's expected block in run_native's terms (the angle 'none' is -1 there)."""
    e = sc["expected"]
    servo = [[t, -1 if a is None else a, p] for t, a, p in e["servo"]]
    final = dict(e["final"])
    final["angle_cdeg"] = -1 if final["angle_cdeg"] is None else final["angle_cdeg"]
    return {"replies": e["replies"], "events": e["events"], "determinants": e["determinants"],
            "servo": servo, "states": e["states"], "final": final}


def generated_rows(seed: int, n: int) -> list[list[int]]:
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


def generated_commands(seed: int, n: int, count: int) -> list[dict]:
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
