"""`gripsense bench firmware`: cycle-exact numbers of the real AVR image in simavr, closed loop with the physics.

- sample_rate_hz: sample rounds of all nine channels per simulated second while holding, lifting and
  compensating, with the detector and telemetry (100 Hz) running; `samples_processed_hz` checks that
  the firmware's own clock (telemetry time_ms) kept up, i.e. no round was dropped.
- cpu_share: cycles in interrupts plus main-loop work (D7 high) over all cycles, same window.
- slip_to_servo_ms: from the slide onset in the physics model that the firmware answered, to the
  rising edge of the first wider servo pulse measured on D11.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from gripsense.firmware_sim.build import build_output
from gripsense.firmware_sim.closed_loop import run_pick

F_CPU_HZ = 16_000_000


@dataclass
class FirmwareBench:
    sample_rate_hz: float
    samples_processed_hz: float
    cpu_share: float
    isr_share: float
    max_pass_us: float
    slip_to_servo_ms: float | None
    slip_to_detection_ms: float | None
    events: list[str]
    object_held: bool
    flash_bytes: int
    static_ram_bytes: int
    window_s: float

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)

    def text(self) -> str:
        lat = "n/a" if self.slip_to_servo_ms is None else f"{self.slip_to_servo_ms:.1f} ms"
        det = "n/a" if self.slip_to_detection_ms is None else f"{self.slip_to_detection_ms:.1f} ms"
        return "\n".join([
            "gripsense firmware on the ATmega2560 (simavr, cycle-exact), closed loop with the bottle physics",
            f"  flash {self.flash_bytes} B, static RAM {self.static_ram_bytes} B",
            f"  sample rate   {self.sample_rate_hz:.1f} Hz (all 9 channels; processed {self.samples_processed_hz:.1f} Hz)",
            f"  CPU share     {self.cpu_share:.3f} (interrupts {self.isr_share:.3f}); longest main-loop pass {self.max_pass_us:.0f} us",
            f"  slip -> servo {lat} (slip -> detection {det}); the paper measured about 1 s",
            f"  events        {', '.join(self.events)}; object held: {self.object_held}",
        ])


def _sizes() -> tuple[int, int]:
    line = [ln for ln in build_output().splitlines() if ln.startswith("flash ")][0]
    words = line.replace(",", "").split()
    return int(words[1]), int(words[5])


def run_bench(seed: int = 11) -> FirmwareBench:
    """The bottle of the paper's Fig. 11 (350 g, mu 0.3): close, lift, slip, compensate."""
    run = run_pick("bottle", mu=0.3, mass_kg=0.35, seed=seed, config={"closing_speed_cdeg_per_s": 6000},
                   total_ms=4600, jerk_after_lift_ms=2000)
    s = run.stats
    if s is None or not s.cycles:
        raise RuntimeError("the bench pick never reached the lift")
    window_s = s.cycles / F_CPU_HZ
    latency = detection = None
    # The slip provoked by the jerk, when the detector is armed: its onset, the firmware's detection,
    # and the first servo pulse wider than before (the compensation reaching the pin).
    slips = [t for t, k in run.event_times if k == "slip_detected" and run.jerk_ms is not None and t >= run.jerk_ms]
    if slips:
        detected = slips[0]
        onsets = [t for t in run.slide_onsets_ms if run.jerk_ms <= t <= detected]
        before = [w for t, w in run.pulses if t <= detected]
        wider = [t for t, w in run.pulses if t > detected and before and w > before[-1] + 0.5]
        if onsets and wider:
            latency = float(wider[0] - onsets[0])
            detection = float(detected - onsets[0])
    flash, ram = _sizes()
    return FirmwareBench(
        sample_rate_hz=s.adc_rounds / window_s,
        samples_processed_hz=run.samples_processed_hz,
        cpu_share=s.cpu_share, isr_share=s.isr_cycles / s.cycles,
        max_pass_us=s.max_pass_cycles / 16.0,
        slip_to_servo_ms=latency, slip_to_detection_ms=detection,
        events=run.kinds(), object_held=run.lifted and not run.dropped and not run.crushed,
        flash_bytes=flash, static_ram_bytes=ram, window_s=window_s)
