"""Sensor chain of the emulated board: FSR 400 pads with datasheet non-idealities, divider, 10-bit ADC; vacuum sensor.

Force in newtons on each sensor -> FSR conductance -> divider voltage -> ADC counts, as the
firmware sees them. Sources:
- Interlink FSR 400 datasheet: actuation about 0.2 N, range 0.2-20 N, conductance roughly
  proportional to force (R about 8 kOhm at 1 N read off the datasheet's force-resistance curve),
  repeatability +-2 % within a part, +-6 % part to part, hysteresis about +10 % (reads higher while
  unloading), drift < 5 % per decade of time under constant load.
- Divider: FSR from 5 V to the ADC pin, 4.7 kOhm to ground (assumption: a common value that puts
  0.4 N near ADC 180 and 20 N near 940); AREF = AVcc = 5 V; ATmega2560 ADC = floor(1024 V / Vref).
- ADC noise sigma 0.5 LSB (assumption, typical for the AVR ADC with a decoupled AREF).
- XGZP6847A vacuum variant: 0.5 V at -100 kPa, 4.5 V at 0 kPa gauge (CFSensor datasheet), on A8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

R_FSR_AT_1N_OHM = 8000.0       # FSR 400: R ~ 8 kOhm * (1 N / F)
R_DIVIDER_OHM = 4700.0
ACTUATION_N = 0.2              # conductance falls off below this (soft turn-on, see conductance())
ADC_NOISE_LSB = 0.5
FORCE_NOISE_REL = 0.003        # short-term repeatability noise per sample (assumption, well inside +-2 %)
HYSTERESIS = 0.10              # +10 % reading while unloading (datasheet)
HYSTERESIS_MEMORY_S = 2.0      # the remembered peak force decays with this time constant (assumption)
DRIFT_PER_DECADE = 0.03        # +3 % per decade of time under load (datasheet bound: < 5 %)
GAIN_SPREAD = 0.06             # part-to-part gain, uniform in +-6 % (datasheet)


def divider_ratio(force_n: float) -> float:
    """V/Vcc of the nominal divider for a force on the FSR: x/(1+x), x = Rm * G(F)."""
    x = R_DIVIDER_OHM * conductance(force_n)
    return x / (1.0 + x)


def conductance(force_n: float) -> float:
    """FSR conductance in siemens: proportional to force above actuation, soft turn-on below it.

    G = F / (8 kOhm N) * F^2 / (F^2 + (F_act/2)^2): within 1 % of proportional above 1 N,
    80 % of it at the 0.2 N actuation force, and nearly open below 0.05 N.
    """
    if force_n <= 0.0:
        return 0.0
    turn_on = force_n * force_n / (force_n * force_n + 0.25 * ACTUATION_N * ACTUATION_N)
    return force_n / R_FSR_AT_1N_OHM * turn_on  # R_FSR_AT_1N_OHM is ohm-newton


def adc_counts(ratio: float) -> int:
    """The ATmega ADC result for V/Vref (already including noise), clamped to 0..1023."""
    return min(1023, max(0, int(math.floor(1024.0 * ratio))))


@dataclass
class FsrChannel:
    """One FSR 400 with its own gain, hysteresis memory and creep state."""

    gain: float = 1.0
    peak_n: float = 0.0
    loaded_s: float = 0.0

    def reading_n(self, force_n: float, dt_s: float) -> float:
        """The force the sensor's resistance corresponds to, after gain, hysteresis and drift."""
        decay = math.exp(-dt_s / HYSTERESIS_MEMORY_S)
        self.peak_n = max(force_n, self.peak_n * decay)
        self.loaded_s = self.loaded_s + dt_s if force_n > ACTUATION_N else 0.0
        f = self.gain * force_n
        if force_n < self.peak_n:
            # unloading reads high: up to +10 % once the force is below half the recent peak
            f += HYSTERESIS * self.gain * force_n * min(1.0, 2.0 * (1.0 - force_n / self.peak_n))
        if self.loaded_s > 0:
            f *= 1.0 + DRIFT_PER_DECADE * math.log10(1.0 + self.loaded_s)
        return f


@dataclass
class SensorChain:
    """Eight FSR channels and the pressure channel, as the ADC sees them; seeded."""

    seed: int = 0
    ideal: bool = False            # True: no spread, noise, hysteresis or drift (for exact tests)
    channels: list[FsrChannel] = field(default_factory=list)

    def __post_init__(self):
        self.rng = np.random.default_rng(self.seed)
        if not self.channels:
            gains = np.ones(8) if self.ideal else 1.0 + self.rng.uniform(-GAIN_SPREAD, GAIN_SPREAD, 8)
            self.channels = [FsrChannel(gain=float(gv)) for gv in gains]

    def sample(self, forces_n, pressure_pa: float, dt_s: float) -> list[int]:
        """Nine ADC counts for one sample: the eight FSRs, then the pressure sensor.

        Plain Python on purpose: for eight values it is about 4x faster than NumPy calls.
        """
        forces = [float(f) for f in forces_n]
        if self.ideal:
            out = [adc_counts(divider_ratio(f)) for f in forces]
            pn = 0.0
        else:
            noise = self.rng.standard_normal(17).tolist()
            out = []
            for i, ch in enumerate(self.channels):
                reading = ch.reading_n(forces[i], dt_s) * (1.0 + FORCE_NOISE_REL * noise[i])
                out.append(adc_counts(divider_ratio(reading) + ADC_NOISE_LSB * noise[8 + i] / 1024.0))
            pn = ADC_NOISE_LSB * noise[16] / 1024.0
        volts = 0.5 + 4.0 * (pressure_pa + 100000.0) / 100000.0
        out.append(adc_counts(volts / 5.0 + pn))
        return out
