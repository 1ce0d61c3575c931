"""Servo calibration: pulse width (µs) -> servo angle -> jaw gap (m), a documented model and its fit.

Model (the firmware's and the emulator's):
- pulse to angle, linear: angle = deg_per_us * (pulse_us - zero_pulse_us); the firmware's
  nominal map is 0.09 deg/µs from 500 µs (500 µs = 0 deg, 2500 µs = 180 deg). Angles measured
  with a protractor, when given, calibrate this map; otherwise the nominal one is used.
- angle to gap, crank linkage: each jaw travels crank_m * (sin(angle - crank_mid) + sin(crank_mid))
  inwards, so gap = open_gap_m - 2 * that; 0 deg is open. A straight-line model
  (gap = open_gap_m - mm_per_deg * angle) is fitted too and kept if it explains the data as well
  (residual standard error), as a rack-and-pinion gripper would.
The calibration gives the firmware its angles: open_angle_cdeg for the wanted open gap and
max_servo_angle_cdeg where the pads would meet minus a margin, and says how much gap one
compensation step (5 deg) takes at each gap.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, least_squares

from gripsense.emulator import actuator
from gripsense.errors import InputError

FILE_FORMAT = "gripsense-servo-calibration"
NOMINAL_ZERO_PULSE_US = 500.0
NOMINAL_DEG_PER_US = 0.09
PULSE_RANGE_US = (500.0, 2500.0)


@dataclass(frozen=True)
class ServoModel:
    """Pulse -> angle -> gap. The defaults are the nominal linkage, the emulator's and the world's
    (`emulator.actuator`, its one source): `ServoModel()` is the gripper with no calibration file."""

    zero_pulse_us: float = NOMINAL_ZERO_PULSE_US
    deg_per_us: float = NOMINAL_DEG_PER_US
    gap_kind: str = "crank"            # "crank" or "linear"
    open_gap_m: float = actuator.OPEN_GAP_M
    crank_m: float = actuator.CRANK_M  # crank: crank radius; linear: unused
    crank_mid_deg: float = round(math.degrees(actuator.CRANK_MID_RAD), 9)   # crank: linkage phase; linear: unused
    m_per_deg: float = 0.0             # linear: gap change per degree

    def angle_deg(self, pulse_us) -> np.ndarray:
        return self.deg_per_us * (np.asarray(pulse_us, dtype=float) - self.zero_pulse_us)

    def pulse_us(self, angle_deg) -> np.ndarray:
        return np.asarray(angle_deg, dtype=float) / self.deg_per_us + self.zero_pulse_us

    def gap_at_angle_m(self, angle_deg) -> np.ndarray:
        a = np.asarray(angle_deg, dtype=float)
        if self.gap_kind == "linear":
            return self.open_gap_m - self.m_per_deg * a
        mid = math.radians(self.crank_mid_deg)
        return self.open_gap_m - 2.0 * self.crank_m * (np.sin(np.radians(a) - mid) + math.sin(mid))

    def gap_m(self, pulse_us) -> np.ndarray:
        return self.gap_at_angle_m(self.angle_deg(pulse_us))

    def angle_for_gap_deg(self, gap_m: float, max_angle_deg: float = 180.0) -> float:
        """The angle (within 0..max_angle_deg, where the gap shrinks monotonically) giving `gap_m`."""
        hi = self._monotonic_limit_deg(max_angle_deg)
        g0, g1 = float(self.gap_at_angle_m(0.0)), float(self.gap_at_angle_m(hi))
        if not g1 <= gap_m <= g0:
            raise InputError(f"servo: a jaw gap of {gap_m * 1000:.1f} mm is outside what the gripper makes "
                             f"({g1 * 1000:.1f}-{g0 * 1000:.1f} mm)")
        return float(brentq(lambda a: float(self.gap_at_angle_m(a)) - gap_m, 0.0, hi)) if g0 != g1 else 0.0

    def _monotonic_limit_deg(self, max_angle_deg: float) -> float:
        if self.gap_kind == "linear":
            return max_angle_deg
        # The crank closes until sin peaks at angle = crank_mid + 90 deg.
        return min(max_angle_deg, self.crank_mid_deg + 90.0)

    def mm_per_step(self, angle_deg: float, step_deg: float = 5.0) -> float:
        """Gap closed (mm) by one compensation step starting at `angle_deg`."""
        return float(self.gap_at_angle_m(angle_deg) - self.gap_at_angle_m(angle_deg + step_deg)) * 1000.0

    def to_dict(self) -> dict:
        d = {"pulse_to_angle": {"zero_pulse_us": self.zero_pulse_us, "deg_per_us": self.deg_per_us},
             "gap_model": {"kind": self.gap_kind, "open_gap_m": self.open_gap_m}}
        if self.gap_kind == "crank":
            d["gap_model"].update(crank_m=self.crank_m, crank_mid_deg=self.crank_mid_deg)
        else:
            d["gap_model"].update(m_per_deg=self.m_per_deg)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ServoModel":
        try:
            p, g = d["pulse_to_angle"], d["gap_model"]
            kind = g["kind"]
            if kind == "crank":
                return cls(float(p["zero_pulse_us"]), float(p["deg_per_us"]), "crank", float(g["open_gap_m"]),
                           float(g["crank_m"]), float(g["crank_mid_deg"]))
            if kind == "linear":
                return cls(float(p["zero_pulse_us"]), float(p["deg_per_us"]), "linear", float(g["open_gap_m"]),
                           m_per_deg=float(g["m_per_deg"]))
            raise KeyError(f"gap_model kind {kind!r}")
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"servo calibration: {exc} missing or invalid; rerun `gripsense calibrate servo`") from None


@dataclass(frozen=True)
class ServoSample:
    pulse_us: float
    gap_m: float
    angle_deg: float | None = None   # protractor reading, optional


@dataclass
class ServoCalibration:
    model: ServoModel
    rms_m: float
    max_abs_m: float
    residual_se_m: float
    alternatives: dict[str, dict] = field(default_factory=dict)
    samples: list[ServoSample] = field(default_factory=list)
    angle_fit_rms_deg: float | None = None

    def firmware_angles(self, open_gap_m: float | None = None, min_gap_m: float = 0.002) -> dict:
        """open_angle_cdeg for `open_gap_m` (default: the widest calibrated gap) and max_servo_angle_cdeg
        where the gap would reach `min_gap_m` (pads never driven into each other)."""
        full = float(self.model.gap_at_angle_m(0.0))
        # a widest measurement the fit passes a rounding error under is still the full opening
        widest = min(max(s.gap_m for s in self.samples), full) if self.samples else full
        open_angle = self.model.angle_for_gap_deg(open_gap_m if open_gap_m is not None else widest)
        lo = float(self.model.gap_at_angle_m(self.model._monotonic_limit_deg(180.0)))
        max_angle = (self.model.angle_for_gap_deg(min_gap_m) if min_gap_m >= lo
                     else self.model._monotonic_limit_deg(180.0))
        return {"open_angle_cdeg": int(round(open_angle * 100)), "max_servo_angle_cdeg": int(math.floor(max_angle * 100))}

    def to_dict(self) -> dict:
        return {"format": FILE_FORMAT, "version": 1, **self.model.to_dict(),
                "fit": {"rms_m": self.rms_m, "max_abs_m": self.max_abs_m, "residual_se_m": self.residual_se_m,
                        "angle_fit_rms_deg": self.angle_fit_rms_deg, "points": len(self.samples)},
                "alternatives": self.alternatives,
                "samples": [{"pulse_us": s.pulse_us, "gap_m": s.gap_m, **({"angle_deg": s.angle_deg}
                             if s.angle_deg is not None else {})} for s in self.samples],
                "firmware": self.firmware_angles(),
                "compensation_mm_per_5deg": {f"{g * 1000:.0f}mm": round(self.model.mm_per_step(
                    self.model.angle_for_gap_deg(g)), 3) for g in _gaps_of_interest(self)}}

    def write(self, path: str | Path) -> Path:
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return p


def _gaps_of_interest(cal: ServoCalibration) -> list[float]:
    gaps = [s.gap_m for s in cal.samples]
    lo, hi = min(gaps), max(gaps)
    return [g for g in np.linspace(lo, hi, 5)[1:-1]]


def fit_servo(samples: list[ServoSample], zero_pulse_us: float = NOMINAL_ZERO_PULSE_US,
              deg_per_us: float = NOMINAL_DEG_PER_US) -> ServoCalibration:
    """Fit the pulse-to-angle map (if angles were measured) and both gap models; keep the better."""
    if len(samples) < 4:
        raise InputError(f"servo calibration: {len(samples)} measurements; give at least 4 pulse widths with their gaps")
    pulses = np.array([s.pulse_us for s in samples], dtype=float)
    gaps = np.array([s.gap_m for s in samples], dtype=float)
    if np.any(pulses < PULSE_RANGE_US[0]) or np.any(pulses > PULSE_RANGE_US[1]):
        raise InputError(f"servo calibration: pulse widths must be within {PULSE_RANGE_US[0]:.0f}-{PULSE_RANGE_US[1]:.0f} µs")
    if np.any(gaps < 0) or np.any(gaps > 0.3):
        raise InputError("servo calibration: gaps must be in metres between 0 and 0.3 (did you give millimetres?)")
    if len(set(pulses.tolist())) < 4:
        raise InputError("servo calibration: need at least 4 different pulse widths")
    angle_rms = None
    measured = [s for s in samples if s.angle_deg is not None]
    if len(measured) >= 2:
        p = np.array([s.pulse_us for s in measured])
        a = np.array([s.angle_deg for s in measured])
        slope, intercept = np.polyfit(p, a, 1)
        if slope <= 0:
            raise InputError("servo calibration: measured angles do not grow with the pulse width; 0 deg is open")
        deg_per_us, zero_pulse_us = float(slope), float(-intercept / slope)
        angle_rms = float(np.sqrt(np.mean((slope * p + intercept - a) ** 2)))
    angles = deg_per_us * (pulses - zero_pulse_us)

    def report(model, n_params):
        r = model.gap_at_angle_m(angles) - gaps
        dof = max(1, len(r) - n_params)
        return model, float(np.sqrt(np.mean(r ** 2))), float(np.max(np.abs(r))), float(np.sqrt(np.sum(r ** 2) / dof))

    slope, g0 = np.polyfit(angles, gaps, 1)
    linear = report(ServoModel(zero_pulse_us, deg_per_us, "linear", float(g0), m_per_deg=float(-slope)), 2)

    def crank_residual(x):
        return ServoModel(zero_pulse_us, deg_per_us, "crank", x[0], x[1], x[2]).gap_at_angle_m(angles) - gaps

    best_crank = None
    for mid0 in (30.0, 60.0, 90.0):  # a few phases: the sine fit has local minima
        x0 = [float(np.max(gaps)), max(1e-3, -slope * 180.0 / np.pi / 2.0), mid0]
        sol = least_squares(crank_residual, x0, bounds=([0.0, 1e-3, -90.0], [0.3, 0.2, 180.0]))
        if best_crank is None or sol.cost < best_crank.cost:
            best_crank = sol
    crank = report(ServoModel(zero_pulse_us, deg_per_us, "crank", *[float(v) for v in best_crank.x]), 3)
    # Keep the crank model only if it beats the straight line by its residual standard error.
    chosen, other = (crank, linear) if crank[3] < linear[3] else (linear, crank)
    model, rms, max_abs, se = chosen
    return ServoCalibration(model, rms, max_abs, se,
                            alternatives={other[0].gap_kind: {**other[0].to_dict()["gap_model"], "rms_m": other[1],
                                                              "residual_se_m": other[3]}},
                            samples=list(samples), angle_fit_rms_deg=angle_rms)


def load_servo_calibration(path: str | Path) -> ServoModel:
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError(f"{p}: servo calibration file not found; run `gripsense calibrate servo`") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON ({exc})") from None
    if data.get("format") != FILE_FORMAT:
        raise InputError(f"{p}: not a gripsense servo calibration file (format {data.get('format')!r})")
    return ServoModel.from_dict(data)


def run_servo_calibration(gripper, prompter, pulses_us, max_angle_cdeg: int | None = None,
                          settle=None, ask_angle: bool = False) -> ServoCalibration:
    """Command each pulse width (`gripper.servo_raw`), ask the person for the jaw gap in mm
    (and the servo angle in degrees if `ask_angle`), then fit. Answers: a number, "s" = skip
    this pulse, "q" = quit. Pulses the firmware would clamp at `max_angle_cdeg` are skipped."""
    from gripsense.calibration.fsr_procedure import CalibrationAborted
    samples: list[ServoSample] = []
    for pulse in pulses_us:
        pulse = float(pulse)
        if not PULSE_RANGE_US[0] <= pulse <= PULSE_RANGE_US[1]:
            raise InputError(f"servo calibration: pulse {pulse:g} µs is outside {PULSE_RANGE_US[0]:.0f}-{PULSE_RANGE_US[1]:.0f} µs")
        if max_angle_cdeg is not None and (pulse - 500.0) * 9.0 > max_angle_cdeg:
            prompter.say(f"pulse {pulse:g} µs: beyond the firmware's max_servo_angle_cdeg={max_angle_cdeg}, skipped")
            continue
        gripper.servo_raw(int(round(pulse)))
        if settle is not None:
            settle()
        values = []
        for what in ("jaw gap between the pads in mm",) + (("servo horn angle in degrees",) if ask_angle else ()):
            answer = prompter.ask(f"pulse {pulse:g} µs sent: measure the {what} [s = skip, q = quit]").strip().lower()
            if answer == "q":
                raise CalibrationAborted("servo calibration: quit by the user; nothing was written")
            if answer == "s":
                values = None
                break
            try:
                values.append(float(answer))
            except ValueError:
                raise InputError(f"servo calibration: {answer!r} is not a number ({what})") from None
        if values is None:
            continue
        samples.append(ServoSample(pulse, values[0] / 1000.0, values[1] if ask_angle else None))
        prompter.say(f"  {pulse:g} µs -> {values[0]:.2f} mm")
    return fit_servo(samples)
