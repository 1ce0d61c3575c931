"""The guided FSR calibration: a person puts known weights on each sensor; readings come from the firmware.

Scriptable: prompts go to a Prompter, which is the console for a person or a list of answers
(a file, or stdin) for tests and repeat runs. Raw ADC counts come from a CountsSource; over the
gripper link (`LinkCountsSource`) they are read by installing, for the duration of the
procedure, an identity table (force_mn = 64 x counts, exact in the firmware's integer
interpolation), so that telemetry's force_mn carries the raw counts; the original tables are
restored afterwards unless new ones were written.
"""

from __future__ import annotations

import queue
import sys
import time
from collections.abc import Iterable
from typing import Protocol

import numpy as np

from gripsense.calibration.fsr import (Divider, FsrCalibrationFile, SensorCalibration, calibrate_sensor,
                                       weight_force_n)
from gripsense.errors import HardwareError, InputError

# The identity table: knots every 68 counts up to 1020, 64 mN per count (max 65280 <= 65535).
IDENTITY_ADC = tuple(range(0, 1021, 68))
IDENTITY_SCALE = 64
IDENTITY_FORCE = tuple(IDENTITY_SCALE * k for k in IDENTITY_ADC)
DEFAULT_WEIGHTS_G = (0.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
# A heavier weight must raise the mean reading by at least this much (the ADC noise is ~0.5 count).
MIN_STEP_COUNTS = 2.0


class CountsSource(Protocol):
    def read_counts(self, channel: int, samples: int) -> np.ndarray:
        """`samples` consecutive raw ADC readings of `channel`."""


class Prompter(Protocol):
    def ask(self, text: str) -> str: ...
    def say(self, text: str) -> None: ...


class ConsolePrompter:
    """A person at the terminal: prompts on stderr, answers from stdin."""

    def ask(self, text: str) -> str:
        print(text, end=" ", file=sys.stderr, flush=True)
        line = sys.stdin.readline()
        if not line:
            raise InputError("FSR calibration: input ended (no terminal?); pass --answers FILE to script the run")
        return line.strip()

    def say(self, text: str) -> None:
        print(text, file=sys.stderr, flush=True)


class ScriptedPrompter:
    """Answers from a list of lines (one per prompt; '' = Enter); messages are collected in `log`."""

    def __init__(self, answers: Iterable[str], echo: bool = False):
        self._answers = iter(list(answers))
        self.log: list[str] = []
        self.echo = echo

    def ask(self, text: str) -> str:
        self.say(text)
        try:
            return next(self._answers).strip()
        except StopIteration:
            raise InputError(f"FSR calibration: the answer script ended at the prompt {text!r}; add answers") from None

    def say(self, text: str) -> None:
        self.log.append(text)
        if self.echo:
            print(text, file=sys.stderr, flush=True)


class CalibrationAborted(InputError):
    """The person quit; nothing was written."""


def run_fsr_calibration(source: CountsSource, prompter: Prompter, channels: Iterable[int] = range(8),
                        weights_g: Iterable[float] = DEFAULT_WEIGHTS_G, divider: Divider = Divider(),
                        samples: int = 50, max_std_counts: float = 4.0, retries: int = 3,
                        force_max_n: float | None = None) -> FsrCalibrationFile:
    """Guide the person through every weight on every channel; fit and tabulate each sensor.

    Answers: Enter = the weight is in place; "s" = skip this sensor; "q" = quit (nothing written).
    A reading whose spread exceeds `max_std_counts` is repeated (the weight is still settling),
    up to `retries` times. Readings must increase with the weight."""
    weights = [float(w) for w in weights_g]
    if len(weights) < 3 or any(b <= a for a, b in zip(weights, weights[1:])):
        raise InputError(f"FSR calibration weights {weights} g: give at least 3, strictly increasing (e.g. 0 50 100 200 500)")
    result = FsrCalibrationFile(divider)
    for ch in channels:
        if not 0 <= ch <= 7:
            raise InputError(f"FSR channel {ch} does not exist: use 0-7")
        forces, counts = [], []
        skipped = False
        for grams in weights:
            what = "nothing (unloaded)" if grams == 0 else f"{grams:g} g"
            answer = prompter.ask(f"sensor {ch}: put {what} on it, centred on the puck, hands off, then Enter "
                                  "[s = skip sensor, q = quit]")
            if answer.lower() == "q":
                raise CalibrationAborted("FSR calibration: quit by the user; nothing was written")
            if answer.lower() == "s":
                prompter.say(f"sensor {ch}: skipped")
                skipped = True
                break
            if answer:
                raise InputError(f"FSR calibration: answer {answer!r} not understood at sensor {ch}, {what}; "
                                 "use Enter, s or q")
            for attempt in range(retries + 1):
                reading = np.asarray(source.read_counts(ch, samples), dtype=float)
                std = float(np.std(reading))
                if std <= max_std_counts:
                    break
                prompter.say(f"  reading unsettled (spread {std:.1f} counts); reading again")
            else:
                raise InputError(f"FSR calibration: sensor {ch} with {what} never settled (spread {std:.1f} counts); "
                                 "check the wiring and that nothing touches the weight")
            mean = float(np.mean(reading))
            if counts and mean < counts[-1] + MIN_STEP_COUNTS:
                raise InputError(f"FSR calibration: sensor {ch} reads {mean:.1f} counts with {what}, not clearly more "
                                 f"than {counts[-1]:.1f} with the lighter weight; is the weight on sensor {ch}?")
            forces.append(weight_force_n(grams))
            counts.append(mean)
            prompter.say(f"  {what}: {forces[-1]:.3f} N -> ADC {mean:.1f} (spread {std:.1f})")
        if skipped:
            continue
        cal = calibrate_sensor(ch, forces, counts, divider, force_max_n)
        result.sensors.append(cal)
        prompter.say(_summary(cal))
    if not result.sensors:
        raise CalibrationAborted("FSR calibration: every sensor was skipped; nothing was written")
    return result


def _summary(cal: SensorCalibration) -> str:
    parts = []
    for name, fit in cal.fits.items():
        mark = "*" if name == cal.chosen else " "
        params = ", ".join(f"{k}={v:.4g}" for k, v in fit.model.params().items())
        parts.append(f"{mark}{name} ({params}): RMS {fit.rms_n * 1000:.0f} mN ({fit.rms_percent:.1f} %), "
                     f"max {fit.max_abs_n * 1000:.0f} mN")
    return (f"sensor {cal.channel}: " + "; ".join(parts) +
            f"; table error up to {cal.table.max_error_percent:.1f} % ({cal.table.max_error_n * 1000:.0f} mN)")


class LinkCountsSource:
    """Raw ADC counts over the gripper link, via the identity table (see the module docstring).

    Use as a context manager: entering saves every channel's table and the telemetry rate,
    installs the identity table; leaving restores what was not replaced by `write_tables`."""

    def __init__(self, link, timeout_s: float = 5.0):
        self.link = link
        self.timeout_s = timeout_s
        self._saved: dict[int, tuple[list[int], list[int]]] = {}
        self._saved_rate: int | None = None
        self._written: set[int] = set()

    def __enter__(self) -> "LinkCountsSource":
        for ch in range(8):
            self._saved[ch] = self.link.fsr_calibration_get(ch)
        rate = self.link.config_get("telemetry_rate_hz")
        if rate == 0:
            self._saved_rate = rate
            self.link.config_set("telemetry_rate_hz", 100)
        for ch in range(8):
            self.link.fsr_calibration_set(ch, list(IDENTITY_ADC), list(IDENTITY_FORCE))
        return self

    def __exit__(self, *exc) -> None:
        for ch, (adc, force) in self._saved.items():
            if ch not in self._written:
                self.link.fsr_calibration_set(ch, adc, force)
        if self._saved_rate is not None:
            self.link.config_set("telemetry_rate_hz", self._saved_rate)

    def read_counts(self, channel: int, samples: int) -> np.ndarray:
        # Drop telemetry queued before the weight was in place.
        while True:
            try:
                self.link.messages.get_nowait()
            except queue.Empty:
                break
        out: list[int] = []
        deadline = time.monotonic() + self.timeout_s
        while len(out) < samples:
            left = deadline - time.monotonic()
            if left <= 0:
                raise HardwareError(f"FSR calibration: no telemetry from {self.link.name} for {self.timeout_s:.0f} s; "
                                    "is the firmware running and telemetry_rate_hz above 0?")
            try:
                msg = self.link.messages.get(timeout=left)
            except queue.Empty:
                continue
            if msg.name == "telemetry":
                out.append(int(round(msg["force_mn"][channel] / IDENTITY_SCALE)))
        return np.asarray(out, dtype=float)

    def write_tables(self, calibration: FsrCalibrationFile, save: bool = True) -> None:
        """Send each calibrated sensor's table (fsr_calibration_set) and store them in EEPROM (config_save)."""
        for s in calibration.sensors:
            self.link.fsr_calibration_set(s.channel, list(s.table.adc_counts), list(s.table.force_mn))
            self._written.add(s.channel)
        # The other channels get their original tables back before saving, so EEPROM holds no identity table.
        for ch, (adc, force) in self._saved.items():
            if ch not in self._written:
                self.link.fsr_calibration_set(ch, adc, force)
                self._written.add(ch)
        if self._saved_rate is not None:  # save the person's telemetry setting, not ours
            self.link.config_set("telemetry_rate_hz", self._saved_rate)
            self._saved_rate = None
        if save:
            self.link.config_save()
