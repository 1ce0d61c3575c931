"""FSR force calibration: ADC counts -> divider voltage -> FSR conductance -> force, fitted per sensor and tabulated.

Circuit (as on the board and in the emulator): the FSR from Vcc to the ADC pin, `divider_ohm`
from the pin to ground, so V = Vcc * Rm / (Rm + R_fsr) and the conductance is
G = 1 / R_fsr = V / (Rm * (Vcc - V)). The ATmega ADC gives counts = floor(1024 * V / Vref); a
reading is taken at the middle of its bin, V = (counts + 0.5) * Vref / 1024.

Models of force against conductance (the FSR 400's datasheet: conductance roughly
proportional to force):
- "linear": F = k * G (one parameter, through the origin);
- "power":  F = a * G^b (two parameters; b = 1 is the linear model).
The chosen model is the one with the smaller residual standard error (RMS corrected for the
number of parameters), so the power law wins only when its extra parameter earns its keep.
The firmware then needs a 16-knot piecewise-linear table from counts to mN; knots are placed
where the curve bends (equidistributing sqrt|d2F/dcount2|, the optimal spacing for linear
interpolation) and the table's own error is checked with the firmware's integer arithmetic.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from gripsense.errors import InputError

GRAVITY_M_S2 = 9.80665
KNOTS = 16
ADC_FULL_SCALE = 1024
ADC_MAX = 1023
FILE_FORMAT = "gripsense-fsr-calibration"
RELATIVE_FLOOR_N = 0.1


@dataclass(frozen=True)
class Divider:
    """The sensor's voltage divider and ADC reference."""
    divider_ohm: float = 4700.0
    vcc_v: float = 5.0
    vref_v: float = 5.0

    def __post_init__(self):
        if not (self.divider_ohm > 0 and self.vcc_v > 0 and self.vref_v > 0):
            raise InputError(f"FSR divider {self} needs positive divider_ohm, vcc_v and vref_v")

    def voltage_v(self, counts) -> np.ndarray:
        return (np.asarray(counts, dtype=float) + 0.5) * self.vref_v / ADC_FULL_SCALE

    def conductance_s(self, counts) -> np.ndarray:
        """FSR conductance in siemens for ADC counts (inf at or above Vcc)."""
        v = self.voltage_v(counts)
        with np.errstate(divide="ignore"):
            return np.where(v < self.vcc_v, v / (self.divider_ohm * (self.vcc_v - v)), np.inf)

    def counts_for_conductance(self, g_s) -> np.ndarray:
        """The (fractional) ADC reading of a conductance: the inverse of conductance_s."""
        x = self.divider_ohm * np.asarray(g_s, dtype=float)
        v = self.vcc_v * x / (1.0 + x)
        return v * ADC_FULL_SCALE / self.vref_v - 0.5


@dataclass(frozen=True)
class FsrModel:
    """F = a * G^b newtons for conductance G in siemens ("linear": b = 1, a = k)."""
    kind: str
    a: float
    b: float = 1.0

    def force_n(self, g_s) -> np.ndarray:
        g = np.maximum(np.asarray(g_s, dtype=float), 0.0)
        return self.a * np.power(g, self.b)

    def params(self) -> dict:
        return {"k_n_per_s": self.a} if self.kind == "linear" else {"a": self.a, "b": self.b}


@dataclass(frozen=True)
class FitReport:
    model: FsrModel
    rms_n: float
    max_abs_n: float
    residual_se_n: float     # sqrt(sum r^2 / (n - p)): the selection criterion
    rms_percent: float       # RMS of the residual relative to the force, over loaded samples
    points: int

    def to_dict(self) -> dict:
        return {"model": self.model.kind, "params": self.model.params(), "rms_n": self.rms_n,
                "max_abs_n": self.max_abs_n, "residual_se_n": self.residual_se_n,
                "rms_percent": self.rms_percent, "points": self.points}


def _check_samples(g_s, force_n, min_points: int):
    g = np.asarray(g_s, dtype=float)
    f = np.asarray(force_n, dtype=float)
    if g.shape != f.shape or g.ndim != 1:
        raise InputError("FSR fit: conductances and forces must be two lists of the same length")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(f))):
        raise InputError("FSR fit: a sample is not finite (a reading at full scale? unload and repeat)")
    loaded = f > 0
    if np.count_nonzero(loaded) < min_points:
        raise InputError(f"FSR fit: need at least {min_points} loaded samples (different weights), got "
                         f"{np.count_nonzero(loaded)}; add weights")
    return g, f


def _report(model: FsrModel, g, f, n_params: int) -> FitReport:
    r = model.force_n(g) - f
    loaded = f > 0
    dof = max(1, len(f) - n_params)
    return FitReport(model=model, rms_n=float(np.sqrt(np.mean(r ** 2))), max_abs_n=float(np.max(np.abs(r))),
                     residual_se_n=float(np.sqrt(np.sum(r ** 2) / dof)),
                     rms_percent=float(100.0 * np.sqrt(np.mean((r[loaded] / f[loaded]) ** 2))), points=len(f))


def fit_conductance_linear(g_s, force_n) -> FitReport:
    """Least-squares F = k * G through the origin (closed form k = sum(F G) / sum(G^2))."""
    g, f = _check_samples(g_s, force_n, 1)
    k = float(np.sum(f * g) / np.sum(g * g))
    return _report(FsrModel("linear", k), g, f, 1)


def fit_power_law(g_s, force_n) -> FitReport:
    """Least-squares F = a * G^b in newtons (started from a log-log line fit, then refined in N)."""
    g, f = _check_samples(g_s, force_n, 2)
    use = (f > 0) & (g > 0)
    if np.count_nonzero(use) < 2 or np.ptp(np.log(g[use])) < 1e-6:
        raise InputError("FSR fit: the power law needs loaded samples at two or more different readings")
    b0, log_a0 = np.polyfit(np.log(g[use]), np.log(f[use]), 1)
    # Fit in log(a) so a stays positive; scale by a typical force so the residual is in N.
    sol = least_squares(lambda p: np.exp(p[0]) * np.power(np.maximum(g, 0.0), p[1]) - f,
                        [log_a0, b0], bounds=([-np.inf, 0.2], [np.inf, 5.0]))
    return _report(FsrModel("power", float(np.exp(sol.x[0])), float(sol.x[1])), g, f, 2)


def choose_fit(fits: list[FitReport]) -> FitReport:
    """The fit with the smallest residual standard error; ties go to the simpler model."""
    return min(fits, key=lambda r: (round(r.residual_se_n, 12), 0 if r.model.kind == "linear" else 1))


@dataclass(frozen=True)
class ForceTable:
    """The firmware's 16-knot table and how well it matches the model (firmware integer arithmetic)."""
    adc_counts: tuple[int, ...]
    force_mn: tuple[int, ...]
    max_error_n: float         # largest |table - model| over counts 0..last knot
    max_error_percent: float   # largest relative error where the model force is >= 0.2 N

    def to_dict(self) -> dict:
        return asdict(self)


def tabulate(model: FsrModel, divider: Divider, force_max_n: float, knots: int = KNOTS) -> ForceTable:
    """A knots-point table from counts to mN for `model`, from 0 up to the reading of `force_max_n`.

    Above its last knot the firmware clamps to the last force, so `force_max_n` is the largest
    force the sensor reports (keep it within the calibrated range: extrapolation is a guess).
    """
    if not 0 < force_max_n <= 65.535:
        raise InputError(f"FSR table: force_max_n={force_max_n} N must be in (0, 65.535] (u16 millinewtons)")
    counts = np.arange(0, ADC_MAX + 1, dtype=float)
    force = model.force_n(divider.conductance_s(counts))
    over = np.nonzero(force >= force_max_n)[0]
    last = int(over[0]) if len(over) else ADC_MAX - 1  # 1023 is the firmware's saturation fault
    last = min(last, ADC_MAX - 1)
    if last < knots - 1:
        raise InputError(f"FSR table: {force_max_n} N is reached at ADC {last}; the divider or model is wrong "
                         "(check divider_ohm)")
    # Knot density ~ sqrt(|F''| / F): de Boor's optimal spacing for linear interpolation, made
    # relative so that small forces (the 0.4 N contact threshold) are as accurate, in percent,
    # as large ones. F is floored at RELATIVE_FLOOR_N to leave the unloaded end alone.
    c = counts[: last + 1]
    f = force[: last + 1]
    curvature = np.abs(np.gradient(np.gradient(f)))
    density = np.sqrt(curvature / np.maximum(f, RELATIVE_FLOOR_N))
    density += 1e-3 * np.max(density) + 1e-12
    cumulative = np.concatenate([[0.0], np.cumsum((density[1:] + density[:-1]) / 2)])
    targets = np.linspace(0.0, cumulative[-1], knots)
    positions = np.interp(targets, cumulative, c)
    adc = np.round(positions).astype(int)
    adc[0], adc[-1] = 0, last
    for i in range(1, knots):            # strictly increasing after rounding
        adc[i] = max(adc[i], adc[i - 1] + 1)
    for i in range(knots - 2, -1, -1):
        adc[i] = min(adc[i], adc[i + 1] - 1)
    force_mn = np.clip(np.round(model.force_n(divider.conductance_s(adc)) * 1000.0), 0, 65535).astype(int)
    force_mn[0] = 0
    force_mn = np.maximum.accumulate(force_mn)
    table = tuple(int(v) for v in adc), tuple(int(v) for v in force_mn)
    err_n, err_pct = table_error(table[0], table[1], model, divider)
    return ForceTable(table[0], table[1], err_n, err_pct)


def table_error(adc_counts, force_mn, model: FsrModel, divider: Divider) -> tuple[float, float]:
    """(max |table - model| in N, max relative error in % where the model force >= 0.2 N), up to the last knot,
    computed with the firmware's own interpolation (gripsense.slip.calibration.adc_to_mn)."""
    from gripsense.slip.calibration import adc_to_mn
    counts = np.arange(0, adc_counts[-1] + 1)
    truth = model.force_n(divider.conductance_s(counts))
    table = np.array([adc_to_mn(adc_counts, force_mn, int(c)) for c in counts]) / 1000.0
    err = np.abs(table - truth)
    loaded = truth >= 0.2
    pct = float(np.max(err[loaded] / truth[loaded]) * 100.0) if np.any(loaded) else 0.0
    return float(np.max(err)), pct


@dataclass
class SensorCalibration:
    channel: int
    samples: list[tuple[float, float]]        # (force_n, adc_counts mean)
    fits: dict[str, FitReport]
    chosen: str
    table: ForceTable

    def to_dict(self) -> dict:
        return {"channel": self.channel,
                "samples": [{"force_n": f, "adc_counts": c} for f, c in self.samples],
                "fits": {k: v.to_dict() for k, v in self.fits.items()}, "chosen": self.chosen,
                "table": self.table.to_dict()}


def calibrate_sensor(channel: int, force_n, adc_counts, divider: Divider = Divider(),
                     force_max_n: float | None = None) -> SensorCalibration:
    """Fit both models to one sensor's (force, counts) samples, choose one, and tabulate it.

    `force_max_n` (default: 1.5 x the largest calibrated force, at most 65 N) is the table's top."""
    f = np.asarray(force_n, dtype=float)
    c = np.asarray(adc_counts, dtype=float)
    if f.shape != c.shape:
        raise InputError(f"FSR channel {channel}: {len(f)} forces but {len(c)} readings")
    if np.any(c >= ADC_MAX):
        raise InputError(f"FSR channel {channel}: a reading is at full scale (1023); that weight is too heavy "
                         "for the divider; use lighter weights or a smaller divider_ohm")
    if np.any(f < 0):
        raise InputError(f"FSR channel {channel}: negative force in the samples")
    g = divider.conductance_s(c)
    fits = {"linear": fit_conductance_linear(g, f)}
    try:
        fits["power"] = fit_power_law(g, f)
    except InputError:
        pass  # too few distinct weights for two parameters; the linear fit still stands
    chosen = choose_fit(list(fits.values()))
    top = force_max_n if force_max_n is not None else min(65.0, 1.5 * float(np.max(f)))
    table = tabulate(chosen.model, divider, top)
    return SensorCalibration(channel, [(float(a), float(b)) for a, b in zip(f, c)], fits, chosen.model.kind, table)


@dataclass
class FsrCalibrationFile:
    """The calibration file: JSON with keys format, version, divider, sensors (see arm/README.md)."""
    divider: Divider
    sensors: list[SensorCalibration] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"format": FILE_FORMAT, "version": 1, "divider": asdict(self.divider),
                "sensors": [s.to_dict() for s in self.sensors]}

    def write(self, path: str | Path) -> Path:
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return p


def load_tables(path: str | Path) -> dict[int, tuple[list[int], list[int]]]:
    """{channel: (adc_counts, force_mn)} from a calibration file, validated as the firmware would."""
    from gripsense.slip.calibration import table_problem
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        if data.get("format") != FILE_FORMAT:
            raise KeyError("format")
        out = {}
        for s in data["sensors"]:
            adc, force = list(s["table"]["adc_counts"]), list(s["table"]["force_mn"])
            problem = table_problem(adc, force)
            if problem:
                raise InputError(f"{p}: channel {s['channel']}: {problem[1]}")
            out[int(s["channel"])] = (adc, force)
        return out
    except FileNotFoundError:
        raise InputError(f"{p}: FSR calibration file not found; run `gripsense calibrate fsr`") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{p}: not a gripsense FSR calibration file ({exc}); rerun `gripsense calibrate fsr`") from None


def weight_force_n(grams: float) -> float:
    """The force of a calibration weight of `grams` resting on the sensor."""
    if not math.isfinite(grams) or grams < 0:
        raise InputError(f"calibration weight {grams!r} g must be a non-negative number of grams")
    return grams / 1000.0 * GRAVITY_M_S2
