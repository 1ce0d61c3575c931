"""Scenario vectors: recorded inputs and outputs of the reference firmware that the C tests replay.

Each scenario drives GripCore sample by sample, either from the physics (World + SensorChain,
seeded) or from a synthetic ADC sequence for edge cases, with host commands at given samples.
`record()` captures inputs and every output; `replay()` runs a stored vector through the Python
reference again and returns the outputs in the same form, so a test can prove the files current.
Format: firmware/BEHAVIOUR.md section 10 and tests/vectors/scenarios/README.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from gripsense.emulator.physics import World
from gripsense.emulator.sensors import SensorChain
from gripsense.protocol import generated as g
from gripsense.slip.calibration import FsrCalibration
from gripsense.slip.grip import DEFAULT_CONFIG, GripCore, pulse_us

FORMAT = "gripsense-scenario/1"


@dataclass
class Step:
    """A host command: at an absolute sample, or `delay` samples after the first event of a kind."""

    name: str
    fields: dict = field(default_factory=dict)
    at: int | None = None
    after: str | None = None
    delay: int = 0


@dataclass
class Scenario:
    name: str
    description: str
    samples: int
    steps: list[Step]
    config: dict = field(default_factory=dict)
    object: str | None = "bottle"         # None: synthetic ADC from `adc`
    mu: float | None = None
    mass_kg: float | None = None
    seed: int = 0
    adc: Callable[[int], list[int]] | None = None
    calibration: list[FsrCalibration] | None = None


def _encode_fields(name: str, fields: dict) -> dict:
    out = dict(fields)
    if "param" in out and isinstance(out["param"], str):
        out["param"] = g.CONFIG_PARAMS[out["param"]].id
    return out


class _Expected:
    """The `expected` block of a vector, collected sample by sample (record and replay share it)."""

    def __init__(self, core: GripCore):
        self.core = core
        self.replies: list[dict] = []
        self.events: list[dict] = [e.to_dict() for e in core.take_events()]
        self.dets: list[list] = []
        self.servo: list[list] = []
        self.states: list[list] = []
        self._angle, self._state = None, core.state

    def reply(self, t: int, reply) -> None:
        self.replies.append({"t": t, **reply.to_dict()})

    def sample(self, t: int, res) -> None:
        self.events.extend(e.to_dict() for e in res.events)
        if res.determinant is not None:
            self.dets.append([t, res.determinant])
        if res.servo_cdeg != self._angle:
            self.servo.append([t, res.servo_cdeg, pulse_us(res.servo_cdeg)])
            self._angle = res.servo_cdeg
        if self.core.state != self._state:
            self.states.append([t, self.core.state.name.lower()])
            self._state = self.core.state

    def block(self) -> dict:
        core = self.core
        return {"replies": self.replies, "events": self.events, "determinants": self.dets, "servo": self.servo,
                "states": self.states,
                "final": {"state": core.state.name.lower(), "angle_cdeg": core.angle,
                          "compensations": core.compensations}}


def record(sc: Scenario) -> dict:
    """Run the scenario and return its vector (inputs and expected outputs)."""
    config = dict(DEFAULT_CONFIG)
    config.update(sc.config)
    calibration = sc.calibration or [FsrCalibration() for _ in range(8)]
    core = GripCore(config=config, calibration=list(calibration))
    world = sensors = None
    if sc.object is not None:
        world = World(sc.object, mu=sc.mu, mass_kg=sc.mass_kg, seed=sc.seed)
        sensors = SensorChain(seed=sc.seed + 1)
    first_event: dict[str, int] = {}
    pending = list(sc.steps)
    adc_rows, commands = [], []
    expected = _Expected(core)
    pulse = None
    for t in range(sc.samples):
        for st in list(pending):
            due = st.at if st.at is not None else (first_event[st.after] + st.delay if st.after in first_event else None)
            if due is not None and due <= t:
                pending.remove(st)
                commands.append({"t": t, "name": st.name, "fields": st.fields})
                core.note_host_frame()
                reply = core.handle(st.name, _encode_fields(st.name, st.fields))
                expected.reply(t, reply)
                if st.name == "grip_lift" and reply.name == "ack" and world is not None:
                    world.start_lift()
        if world is not None:
            forces = world.step(pulse)
            adc = sensors.sample(forces, world.vacuum_pa, 0.001)
        else:
            adc = [int(a) for a in sc.adc(t)]
        adc_rows.append(adc)
        res = core.step(adc)
        for e in res.events:
            first_event.setdefault(e.kind.name.lower(), t)
        expected.sample(t, res)
        pulse = None if res.servo_cdeg is None else pulse_us(res.servo_cdeg)
    return {
        "format": FORMAT, "name": sc.name, "description": sc.description,
        "schema_hash": f"{g.SCHEMA_HASH:08x}", "config": config,
        "calibration": [c.to_dict() for c in calibration], "pressure_sensor": True,
        "adc": adc_rows, "commands": commands,
        "expected": expected.block(),
        **({"physics": {"object": sc.object, "mu": sc.mu, "mass_kg": sc.mass_kg, "seed": sc.seed,
                        "world_final": _world_summary(world)}} if world is not None else {}),
    }


def _world_summary(world: World) -> dict:
    s = world.state()
    return {"lifted": s.lifted, "dropped": s.dropped, "crushed": s.crushed,
            "object_z_m": round(float(s.object_z_m), 4), "slide_m": round(float(s.slide_m), 4),
            "peak_normal_force_n": round(float(s.peak_normal_force_n), 3)}


def replay(vector: dict) -> dict:
    """Run a stored vector's inputs through the Python reference; the `expected` block it produces."""
    cal = [FsrCalibration(tuple(c["adc_counts"]), tuple(c["force_mn"])) for c in vector["calibration"]]
    core = GripCore(config=dict(vector["config"]), calibration=cal, pressure_sensor=vector["pressure_sensor"])
    expected = _Expected(core)
    by_t: dict[int, list[dict]] = {}
    for c in vector["commands"]:
        by_t.setdefault(c["t"], []).append(c)
    for t, adc in enumerate(vector["adc"]):
        for c in by_t.get(t, []):
            core.note_host_frame()
            expected.reply(t, core.handle(c["name"], _encode_fields(c["name"], c["fields"])))
        expected.sample(t, core.step(adc))
    return expected.block()


# -- the scenarios ------------------------------------------------------------------------------

PATTERN = [900, 600, 300, 150, 850, 550, 280, 120]   # a held object's ADC pattern (synthetic cases)


def _synthetic_grip(t: int, contact_at: int = 20) -> list[int]:
    """ADC rising to PATTERN from contact_at, zero before: a grip without physics."""
    if t < contact_at:
        return [0] * 8 + [512]
    k = min(1.0, (t - contact_at + 1) / 10)
    return [int(a * k * 0.6) for a in PATTERN] + [512]


def _shift_pattern(t: int, start: int) -> list[int]:
    """PATTERN held, then from `start` the pattern rotates across the sensors (a slip)."""
    base = [int(a * 0.6) for a in PATTERN]
    if t < start:
        return base + [512]
    phase = ((t - start) % 64) / 64
    out = []
    for i in range(8):
        j = (i + 1) % 4 + 4 * (i // 4)
        out.append(int(base[i] * (1 - phase) + base[j] * phase))
    return out + [512]


def scenarios() -> list[Scenario]:
    close = Step("grip_close", at=0)
    lift = Step("grip_lift", after="contact", delay=300)
    fast = {"closing_speed_cdeg_per_s": 6000}
    return [
        Scenario("bottle_slip_compensated", "PET bottle, 350 g, mu 0.3: slips at lift, one or more "
                 "compensations hold it", 3500, [close, lift], config=fast, object="bottle", mu=0.3,
                 mass_kg=0.35, seed=11),
        Scenario("bottle_no_compensation", "the same bottle with max_compensations = 0: slip "
                 "detected, limit_reached, the bottle stays behind", 3000, [close, lift],
                 config={**fast, "max_compensations": 0}, object="bottle", mu=0.3, mass_kg=0.35, seed=11),
        Scenario("cup_force_limit", "paper cup with max_grip_force_mn 2500: closing stops at the force "
                 "limit or contact, the cup is lifted uncrushed", 3000, [close, lift],
                 config={**fast, "max_grip_force_mn": 2500}, object="paper_cup", seed=5),
        Scenario("box_hold", "cardboard box: contact, lift, no slip", 3000, [close, lift], config=fast,
                 object="box", seed=3),
        Scenario("ball_lift", "ball: contact, lift, held", 3000, [close, lift], config=fast, object="ball", seed=4),
        Scenario("wooden_block_hold_release", "wooden block: hold, lift, then open", 3000,
                 [close, lift, Step("grip_open", after="lifted", delay=1500)], config=fast,
                 object="wooden_block", seed=6),
        Scenario("empty_no_contact", "nothing between the jaws: closing ends at max_servo_angle_cdeg "
                 "with limit_reached no_contact", 1400, [close],
                 config={"closing_speed_cdeg_per_s": 12000}, object=None, adc=lambda t: [0] * 8 + [512]),
        Scenario("commands_and_refusals", "every refusal: bad values, bad states, unknown parameter, "
                 "bad calibration; servo_raw; grip_hold while closing", 400, [
                     Step("grip_lift", at=0),
                     Step("config_set", {"param": "slip_threshold_micro", "value": 0}, at=1),
                     Step("config_set", {"param": "telemetry_rate_hz", "value": 300}, at=2),
                     Step("config_set", {"param": 99, "value": 1}, at=3),
                     Step("config_get", {"param": "correlation_window"}, at=4),
                     Step("fsr_calibration_set", {"channel": 8, "adc_counts": list(range(16)),
                                                  "force_mn": list(range(16))}, at=5),
                     Step("fsr_calibration_set", {"channel": 0, "adc_counts": [0] * 16,
                                                  "force_mn": list(range(16))}, at=6),
                     Step("fsr_calibration_set", {"channel": 0, "adc_counts": list(range(16)),
                                                  "force_mn": list(range(16, 0, -1))}, at=7),
                     Step("servo_raw", {"pulse_us": 100}, at=8),
                     Step("servo_raw", {"pulse_us": 1500}, at=9),
                     Step("servo_raw", {"pulse_us": 2500}, at=10),
                     Step("grip_close", at=20),
                     Step("grip_close", at=21),
                     Step("servo_raw", {"pulse_us": 1000}, at=22),
                     Step("grip_hold", at=50),
                     Step("config_set", {"param": "ignore_after_lift", "value": 5}, at=60),
                     Step("config_reset", at=70),
                     Step("grip_open", at=80),
                     Step("heartbeat", at=90),
                 ], object=None, adc=lambda t: [0] * 8 + [512]),
        Scenario("lift_ignore_and_holdoff", "a synthetic slip right after the lift: the first "
                 "ignore_after_lift determinants are ignored, then slips, hold-off, compensation ramp",
                 1200, [close, Step("grip_lift", at=150)],
                 config={"ignore_after_lift": 5, "holdoff_after_compensation_ms": 200},
                 object=None, adc=lambda t: _shift_pattern(t, 150) if t >= 40 else _synthetic_grip(t)),
        Scenario("max_compensations_limit", "a slip that never stops: compensations up to the "
                 "limit, then limit_reached every hold-off", 1500, [close],
                 config={"max_compensations": 3, "holdoff_after_compensation_ms": 100},
                 object=None, adc=lambda t: _shift_pattern(t, 100) if t >= 40 else _synthetic_grip(t)),
        Scenario("max_servo_angle_limit", "compensation steps clamp at max_servo_angle_cdeg",
                 1500, [close], config={"max_servo_angle_cdeg": 1000, "holdoff_after_compensation_ms": 100,
                                        "closing_speed_cdeg_per_s": 36000},
                 object=None, adc=lambda t: _shift_pattern(t, 100) if t >= 25 else _synthetic_grip(t, 25)),
        Scenario("saturation_fault", "a sensor at full scale while holding: fault, servo kept; "
                 "grip_open leaves the fault", 400, [close, Step("grip_open", at=300)], object=None,
                 adc=lambda t: ([1023] + _synthetic_grip(t)[1:]) if 200 <= t < 250 else _synthetic_grip(t)),
        Scenario("saturated_sensor_during_release", "a sensor shorted to full scale: fault while holding, "
                 "grip_open still opens all the way (no fault while opening or open), grip_close faults at once",
                 700, [close, Step("grip_open", at=150), Step("grip_close", at=650)], object=None,
                 adc=lambda t: ([1023] + _synthetic_grip(t)[1:]) if t >= 100 else _synthetic_grip(t)),
        Scenario("zero_variance_reference", "all sensors equal at contact: the reference is retried "
                 "until the pattern has variance", 300, [close], object=None,
                 adc=lambda t: ([0] * 8 if t < 20 else [400] * 8 if t < 100 else [int(a * 0.6) for a in PATTERN])
                 + [512]),
        Scenario("vacuum_seal_and_leak", "pressure falls below -60 kPa (sealed), rises past the "
                 "hysteresis (leak), then leaves the sensor's range (fault)", 600, [], object=None,
                 adc=lambda t: [0] * 8 + [_pressure_adc(t)]),
        Scenario("host_lost_while_holding", "no host frame for host_timeout_ms while holding", 700,
                 [close, Step("heartbeat", at=650)], config={"host_timeout_ms": 300}, object=None,
                 adc=_synthetic_grip),
    ]


def _pressure_adc(t: int) -> int:
    """A pressure trace in ADC counts: 0 kPa, ramp to -80 kPa, back to -40 kPa, then out of range."""
    if t < 100:
        kpa = 0.0
    elif t < 300:
        kpa = -80.0 * (t - 100) / 200
    elif t < 450:
        kpa = -80.0 + 40.0 * (t - 300) / 150
    elif t < 550:
        kpa = -40.0
    else:
        return 1023      # 5 V: outside the sensor's 0.5-4.5 V
    volts = 0.5 + 4.0 * (kpa + 100.0) / 100.0
    return int(volts / 5.0 * 1024)


def write_all(directory: str | Path) -> list[Path]:
    """Regenerate every scenario vector into `directory`; returns the paths written."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for sc in scenarios():
        vec = record(sc)
        path = directory / f"{sc.name}.json"
        path.write_text(dump(vec))
        paths.append(path)
    return paths


def dump(vector: dict) -> str:
    """JSON with one ADC row per line: diffable, and compact enough to keep in git."""
    adc = vector["adc"]
    body = dict(vector)
    body["adc"] = "@ADC@"
    text = json.dumps(body, indent=1)
    rows = ",\n  ".join(json.dumps(r, separators=(",", ":")) for r in adc)
    return text.replace('"@ADC@"', "[\n  " + rows + "\n ]") + "\n"
