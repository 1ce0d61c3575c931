"""`gripsense bench firmware`: cycle-exact numbers of the real AVR image in simavr.

- Load, on fixed inputs: the emulator's bottle vector (tests/vectors/scenarios/bottle_slip_compensated.json)
  replayed through the simulated ADC, from the lift to the end (holding, the slip, the compensation),
  with the detector and telemetry at 100 Hz running. sample_rate_hz = sample rounds of all nine
  channels per simulated second; samples_processed_hz = the rate of the firmware's own clock
  (telemetry time_ms), equal when no round was dropped; cpu_share = cycles in interrupts plus
  main-loop work (D7 high) over all cycles; max_pass_us = the longest main-loop pass (D7 high without
  a break) over the whole vector, closing and contact included, and over the closed-loop pick.
- Latency, closed loop with the physics: the bottle is lifted, then the arm jerks upwards while the
  detector is armed. Over `slips` runs (>= 50 by default; seeds from `seed` on, the jerk moved by
  0-19 ms so that the slip falls at every phase of the 20 ms servo frame): from the slide onset in
  the physics model to the sample that decided the slip (its firmware time_ms on the run's clock, not
  the event's arrival on the UART; slip_to_detection_ms), to the rising edge of the first wider
  servo pulse measured on D11 (slip_to_servo_ms_median, _p95; slip_to_servo_ms = the median), and
  to the servo standing at the compensated angle, modelled from the MG995 datasheet speed
  (slip_to_servo_reached_ms_median, _p95). Beside them, the p95 the same runs would give if the new
  width waited for the next 50 Hz frame (slip_to_servo_ms_p95_fixed_frames: the baseline).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from gripsense.firmware_sim.build import build_output
from gripsense.firmware_sim.closed_loop import PickRun, run_pick

F_CPU_HZ = 16_000_000
# TowerPro MG995 datasheet: 0.20 s per 60 degrees at 4.8 V (0.16 s at 6 V): the slower figure, in pulse
# microseconds per millisecond (9 cdeg per us): 6000 cdeg / 9 / 200 ms.
MG995_US_PER_MS = 6000 / 9 / 200
SERVO_FRAME_MS = 20.0
SAMPLE_MS = 1.0          # one firmware sample
LATENCY_SLIPS = 50


SCENARIO = Path(__file__).resolve().parents[3] / "tests" / "vectors" / "scenarios" / "bottle_slip_compensated.json"


@dataclass
class FirmwareBench:
    sample_rate_hz: float
    samples_processed_hz: float
    cpu_share: float
    isr_share: float
    max_pass_us: float
    slip_to_servo_ms: float | None          # = slip_to_servo_ms_median
    slip_to_servo_ms_median: float | None
    slip_to_servo_ms_p95: float | None
    slip_to_servo_ms_p95_fixed_frames: float | None
    slip_to_servo_reached_ms_median: float | None
    slip_to_servo_reached_ms_p95: float | None
    slips_measured: int
    slip_to_detection_ms: float | None      # median
    events: list[str]
    object_held: bool
    flash_bytes: int
    static_ram_bytes: int
    window_s: float
    cpu_share_closed_loop: float

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)

    def text(self) -> str:
        def ms(v):
            return "n/a" if v is None else f"{v:.1f} ms"
        return "\n".join([
            "gripsense firmware on the ATmega2560 (simavr 1.6, cycle-exact)",
            f"  flash {self.flash_bytes} B, static RAM {self.static_ram_bytes} B",
            f"  sample rate   {self.sample_rate_hz:.1f} Hz (all 9 channels; processed {self.samples_processed_hz:.1f} Hz)",
            f"  CPU share     {self.cpu_share:.3f} (interrupts {self.isr_share:.3f}) on the bottle vector; "
            f"{self.cpu_share_closed_loop:.3f} closed loop; longest main-loop pass {self.max_pass_us:.0f} us",
            f"  slip -> pulse median {ms(self.slip_to_servo_ms_median)}, p95 {ms(self.slip_to_servo_ms_p95)} "
            f"over {self.slips_measured} slips (p95 with fixed 50 Hz frames {ms(self.slip_to_servo_ms_p95_fixed_frames)}; "
            f"slip -> detection median {ms(self.slip_to_detection_ms)}); the paper measured about 1 s",
            f"  slip -> servo at the compensated angle (MG995 datasheet 0.20 s/60 deg) median "
            f"{ms(self.slip_to_servo_reached_ms_median)}, p95 {ms(self.slip_to_servo_reached_ms_p95)}",
            f"  events        {', '.join(self.events)}; object held: {self.object_held}",
        ])


def _sizes() -> tuple[int, int]:
    line = [ln for ln in build_output().splitlines() if ln.startswith("flash ")][0]
    words = line.replace(",", "").split()
    return int(words[1]), int(words[5])


@dataclass
class Load:
    sample_rate_hz: float
    samples_processed_hz: float
    cpu_share: float
    isr_share: float
    max_pass_us: float
    window_s: float


def replay_load(path: Path = SCENARIO) -> Load:
    """CPU load of the image on a scenario vector's ADC rows, from its lift command to its end."""
    import tempfile

    from gripsense.firmware_sim.eeprom import image
    from gripsense.firmware_sim.simavr import SimBoard
    from gripsense.protocol import generated as g
    from gripsense.protocol.framing import encode_frame

    sc = json.loads(Path(path).read_text())
    config = dict(sc["config"], telemetry_rate_hz=100)
    rows = sc["adc"]
    lift = next(c["t"] for c in sc["commands"] if c["name"] == "grip_lift")
    with tempfile.TemporaryDirectory() as tmp:
        eeprom = Path(tmp) / "eeprom.bin"
        eeprom.write_bytes(image(config, sc["calibration"]))
        with SimBoard(eeprom_path=eeprom) as sim:
            sim.queue_adc(0, rows)
            sim.inject_at(0, encode_frame("identify_request", {"schema_hash": g.SCHEMA_HASH}, 1)
                          + encode_frame("grip_close", {}, 2))
            sim.inject_at(lift, encode_frame("grip_lift", {}, 3))
            while sim.rounds() < lift:
                sim.run_ms(5)
            s0 = sim.stats()
            seen = []                 # (simulated time us when it arrived, firmware time_ms)
            end = sim.time_us + (len(rows) - lift - 20) * 1000
            while sim.time_us < end:
                seen += [(sim.time_us, m["time_ms"]) for m in sim.run_ms(2) if m.name == "telemetry"]
            s1 = sim.stats()
    d = {k: getattr(s1, k) - getattr(s0, k) for k in ("cycles", "isr_cycles", "busy_cycles", "adc_rounds")}
    window_s = d["cycles"] / F_CPU_HZ
    (u0, t0), (u1, t1) = seen[0], seen[-1]
    return Load(sample_rate_hz=d["adc_rounds"] / window_s,
                samples_processed_hz=(t1 - t0) / ((u1 - u0) / 1e6),
                cpu_share=(d["isr_cycles"] + d["busy_cycles"]) / d["cycles"], isr_share=d["isr_cycles"] / d["cycles"],
                max_pass_us=max(s0.max_pass_cycles, s1.max_pass_cycles) / 16.0, window_s=window_s)


@dataclass
class SlipLatency:
    """One provoked slip, times from its onset in the physics model (ms)."""
    seed: int
    detection_ms: float
    pulse_ms: float              # to the rising edge of the first wider pulse on D11
    fixed_frame_ms: float        # the same with the next regular 50 Hz frame instead
    reached_ms: float            # to the servo at the compensated angle at datasheet speed


def _reached_ms(rises: list[tuple[float, float]], start_width: float, final_width: float) -> float | None:
    """When a servo that slews at MG995_US_PER_MS toward the latest pulse's width stands at final_width."""
    pos = start_width
    for (t, w), (t_next, _) in zip(rises, rises[1:] + [(rises[-1][0] + 1000.0, 0.0)]):
        if w >= final_width - 0.5 and pos + MG995_US_PER_MS * (t_next - t) >= final_width - 0.5:
            return t + max(0.0, final_width - 0.5 - pos) / MG995_US_PER_MS
        step = MG995_US_PER_MS * (t_next - t)
        pos = min(w, pos + step) if w > pos else max(w, pos - step)
    return None


def slip_latency(run: PickRun, seed: int) -> SlipLatency | None:
    """The provoked slip of one closed-loop run, or None when the jerk caused none the detector caught."""
    if run.jerk_ms is None or not run.telemetry:
        return None
    # The firmware's own sample clock, not the arrival of the event on the UART: behind a telemetry
    # frame in the queue the event arrives a millisecond or two after the sample that decided, when the
    # restarted frame has already risen (read as the width before the compensation, the latency came out
    # one whole frame long). Telemetry of sample t arrives in run millisecond t + offset at the earliest.
    offset = min(ms - fw for ms, fw in run.telemetry)
    slips = [t + offset for t, k, _, _ in run.events if k == "slip_detected" and t + offset >= run.jerk_ms]
    if not slips:
        return None
    detected = slips[0]
    onsets = [t for t in run.slide_onsets_ms if run.jerk_ms <= t <= detected]
    # The decision's stamp is a whole millisecond: the detecting sample ran in the millisecond before
    # it, and a frame it restarted may rise inside that millisecond, before the stamp.
    decided = detected - SAMPLE_MS
    before = [(t, w) for t, w in run.pulse_rises_ms if t <= decided]
    if not onsets or not before:
        return None
    onset, width = onsets[0], before[-1][1]
    after = [(t, w) for t, w in run.pulse_rises_ms if t > decided]
    wider = [t for t, w in after if w > width + 0.5]
    if not wider:
        return None
    # The regular frame grid continued past the detection: the first of its rises after it.
    grid = before[-1][0]
    while grid <= detected:
        grid += SERVO_FRAME_MS
    final = max(w for t, w in after if t <= detected + 500)
    reached = _reached_ms([(t, w) for t, w in after if t <= detected + 1000], width, final)
    return SlipLatency(seed=seed, detection_ms=detected - onset, pulse_ms=wider[0] - onset,
                       fixed_frame_ms=grid - onset, reached_ms=(reached if reached is not None else float("nan")) - onset)


def _pick(seed: int, jerk_after_lift_ms: int, total_ms: int) -> PickRun:
    return run_pick("bottle", mu=0.3, mass_kg=0.35, seed=seed, config={"closing_speed_cdeg_per_s": 6000},
                    total_ms=total_ms, jerk_after_lift_ms=jerk_after_lift_ms)


def slip_latencies(slips: int, seed: int, first: PickRun | None = None, progress=None) -> list[SlipLatency]:
    """`slips` provoked slips, seeds from `seed` on, each jerk 0-19 ms later than the last (the frame phase)."""
    out: list[SlipLatency] = []
    tries = 0
    while len(out) < slips and tries < 2 * slips:
        s = seed + tries
        run = first if tries == 0 and first is not None else _pick(s, 2000 + (tries * 7) % 20, 3700)
        tries += 1
        lat = slip_latency(run, s)
        if lat is not None:
            out.append(lat)
        if progress:
            progress(f"slip {len(out)}/{slips} (seed {s}): "
                     + ("no slip caught" if lat is None else
                        f"detection {lat.detection_ms:.0f} ms, pulse {lat.pulse_ms:.1f} ms"))
    return out


def _percentile(values: list[float], q: float) -> float | None:
    import numpy as np
    vals = [v for v in values if v == v]
    return float(np.percentile(vals, q)) if vals else None


def run_bench(seed: int = 11, slips: int = LATENCY_SLIPS, progress=None) -> FirmwareBench:
    """Load on the emulator's bottle vector; latency with the bottle of the paper's Fig. 11 (350 g, mu 0.3)."""
    load = replay_load()
    run = _pick(seed, 2000, 4600)
    s = run.stats
    if s is None or not s.cycles:
        raise RuntimeError("the bench pick never reached the lift")
    lats = slip_latencies(slips, seed, first=run, progress=progress)
    import statistics
    pulse = [x.pulse_ms for x in lats]
    flash, ram = _sizes()
    return FirmwareBench(
        sample_rate_hz=load.sample_rate_hz, samples_processed_hz=load.samples_processed_hz,
        cpu_share=load.cpu_share, isr_share=load.isr_share,
        max_pass_us=max(load.max_pass_us, s.max_pass_cycles / 16.0),
        slip_to_servo_ms=statistics.median(pulse) if pulse else None,
        slip_to_servo_ms_median=statistics.median(pulse) if pulse else None,
        slip_to_servo_ms_p95=_percentile(pulse, 95),
        slip_to_servo_ms_p95_fixed_frames=_percentile([x.fixed_frame_ms for x in lats], 95),
        slip_to_servo_reached_ms_median=_percentile([x.reached_ms for x in lats], 50),
        slip_to_servo_reached_ms_p95=_percentile([x.reached_ms for x in lats], 95),
        slips_measured=len(lats),
        slip_to_detection_ms=statistics.median([x.detection_ms for x in lats]) if lats else None,
        events=run.kinds(), object_held=run.lifted and not run.dropped and not run.crushed,
        flash_bytes=flash, static_ram_bytes=ram, window_s=load.window_s,
        cpu_share_closed_loop=s.cpu_share)
