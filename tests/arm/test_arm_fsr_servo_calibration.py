"""FSR calibration (divider maths, fits, 16-knot tables, the guided procedure) and servo calibration."""

import json
import math

import numpy as np
import pytest

from gripsense.calibration.fsr import (Divider, FsrModel, calibrate_sensor, fit_conductance_linear, fit_power_law,
                                       load_tables, tabulate, weight_force_n)
from gripsense.calibration.fsr_procedure import (IDENTITY_ADC, IDENTITY_FORCE, IDENTITY_SCALE, CalibrationAborted,
                                                 ScriptedPrompter, run_fsr_calibration)
from gripsense.calibration.servo import ServoSample, fit_servo, load_servo_calibration
from gripsense.errors import InputError
from gripsense.slip.calibration import adc_to_mn, table_problem

DIVIDER = Divider(divider_ohm=4700.0, vcc_v=5.0, vref_v=5.0)


class FsrBench:
    """Our own test bench: FSRs with F = a G^b, the divider, a flooring 10-bit ADC with noise.

    It is both the person (answers prompts by putting the named weight on the named sensor)
    and the counts source (reads the loaded sensor)."""

    def __init__(self, a, b, seed=0, noise_lsb=0.5, settle_reads=0):
        self.a, self.b = a, b
        self.rng = np.random.default_rng(seed)
        self.noise_lsb = noise_lsb
        self.load_n = {ch: 0.0 for ch in range(8)}
        self.settle_reads = settle_reads
        self.log = []

    def conductance(self, force_n):
        return (force_n / self.a) ** (1.0 / self.b) if force_n > 0 else 0.0

    def counts(self, force_n):
        x = DIVIDER.divider_ohm * self.conductance(force_n)
        ratio = x / (1 + x)
        return min(1023, max(0, math.floor(1024 * ratio + self.rng.normal(0, self.noise_lsb))))

    # Prompter
    def ask(self, text):
        self.log.append(text)
        ch = int(text.split()[1].rstrip(":"))
        grams = 0.0 if "nothing" in text else float(text.split("put ")[1].split(" g")[0])
        self.load_n = {c: 0.0 for c in range(8)}
        self.load_n[ch] = weight_force_n(grams)
        return ""

    def say(self, text):
        self.log.append(text)

    # CountsSource
    def read_counts(self, channel, samples):
        if self.settle_reads > 0:  # a weight still rocking: a wide spread
            self.settle_reads -= 1
            return np.array([self.counts(self.load_n[channel]) + 30 * (i % 2) for i in range(samples)], float)
        return np.array([self.counts(self.load_n[channel]) for _ in range(samples)], float)


def test_divider_round_trip_and_known_value():
    # 2.5 V at the pin: R_fsr = Rm, G = 1 / 4700 S.
    counts = 2.5 / 5.0 * 1024 - 0.5
    assert DIVIDER.conductance_s(counts) == pytest.approx(1 / 4700.0)
    g = np.array([1e-6, 1e-5, 1e-4, 1e-3])
    np.testing.assert_allclose(DIVIDER.conductance_s(DIVIDER.counts_for_conductance(g)), g, rtol=1e-12)


def test_fits_recover_exact_models():
    g = np.linspace(1e-5, 3e-4, 12)
    lin = fit_conductance_linear(g, 8000.0 * g)
    assert lin.model.a == pytest.approx(8000.0) and lin.rms_n < 1e-12
    pw = fit_power_law(g, 2000.0 * g ** 0.85)
    assert pw.model.a == pytest.approx(2000.0, rel=1e-6) and pw.model.b == pytest.approx(0.85, rel=1e-6)
    # The one-parameter model cannot follow a real power law: its error says so.
    assert fit_conductance_linear(g, 2000.0 * g ** 0.85).rms_n > 100 * pw.rms_n


@pytest.mark.parametrize("model", [FsrModel("linear", 8000.0), FsrModel("power", 2500.0, 0.88),
                                   FsrModel("power", 30000.0, 1.15)])
def test_table_is_valid_for_the_firmware_and_accurate(model):
    table = tabulate(model, DIVIDER, force_max_n=20.0)
    assert table_problem(table.adc_counts, table.force_mn) is None
    assert len(table.adc_counts) == 16 and table.adc_counts[0] == 0
    assert table.force_mn[-1] == pytest.approx(20000, rel=0.02)
    # Within the FSR's own ±2 % repeatability everywhere above 0.2 N (firmware integer maths).
    assert table.max_error_percent < 2.0
    c = 400
    truth = float(model.force_n(DIVIDER.conductance_s(c)))
    assert adc_to_mn(table.adc_counts, table.force_mn, c) / 1000 == pytest.approx(truth, rel=0.02)


def test_identity_table_reads_raw_counts_exactly():
    assert table_problem(IDENTITY_ADC, IDENTITY_FORCE) is None
    for adc in range(0, 1021):
        assert adc_to_mn(IDENTITY_ADC, IDENTITY_FORCE, adc) == IDENTITY_SCALE * adc


def test_guided_procedure_on_a_bench_chooses_the_right_model(tmp_path):
    bench = FsrBench(a=2500.0, b=0.85, seed=1)
    cal = run_fsr_calibration(bench, bench, channels=[0, 5], weights_g=[0, 20, 50, 100, 200, 500, 1000, 1500],
                              divider=DIVIDER)
    assert [s.channel for s in cal.sensors] == [0, 5]
    for s in cal.sensors:
        assert s.chosen == "power"
        assert s.fits["power"].model.b == pytest.approx(0.85, abs=0.05)
        assert s.fits["power"].rms_n < s.fits["linear"].rms_n
        # The firmware table gives back the bench's true force within 3 %, the contact threshold included.
        bench.noise_lsb = 0.0
        for force in (0.2, 0.4, 1.0, 5.0, 10.0):
            c = bench.counts(force)
            assert adc_to_mn(s.table.adc_counts, s.table.force_mn, c) / 1000 == pytest.approx(force, rel=0.03)
        bench.noise_lsb = 0.5
    path = cal.write(tmp_path / "fsr.json")
    data = json.loads(path.read_text())
    assert set(data) == {"format", "version", "divider", "sensors"}
    assert set(data["sensors"][0]) == {"channel", "samples", "fits", "chosen", "table"}
    tables = load_tables(path)
    assert list(tables) == [0, 5] and len(tables[0][0]) == 16


def test_linear_sensor_keeps_the_simpler_model():
    bench = FsrBench(a=8000.0, b=1.0, seed=2, noise_lsb=0.5)
    cal = run_fsr_calibration(bench, bench, channels=[3], divider=DIVIDER)
    s = cal.sensors[0]
    assert s.fits["linear"].model.a == pytest.approx(8000.0, rel=0.05)
    assert s.fits["linear"].rms_percent < 5.0


def test_unsettled_reading_is_repeated():
    bench = FsrBench(a=8000.0, b=1.0, seed=3, settle_reads=2)
    cal = run_fsr_calibration(bench, bench, channels=[1], weights_g=[0, 100, 200, 500], divider=DIVIDER)
    assert any("unsettled" in line for line in bench.log)
    assert cal.sensors[0].channel == 1


def test_scripted_answers_skip_and_quit():
    bench = FsrBench(a=8000.0, b=1.0)
    prompter = ScriptedPrompter(["s", "", "", "", ""])
    # Sensor 0 skipped, sensor 1 calibrated from scripted Enters (bench loads nothing: readings flat).
    with pytest.raises(InputError, match="not clearly more than"):
        run_fsr_calibration(bench, prompter, channels=[0, 1], weights_g=[0, 100, 200, 500], divider=DIVIDER)
    with pytest.raises(CalibrationAborted, match="nothing was written"):
        run_fsr_calibration(bench, ScriptedPrompter(["q"]), channels=[0], weights_g=[0, 100, 200], divider=DIVIDER)
    with pytest.raises(InputError, match="answer script ended"):
        run_fsr_calibration(bench, ScriptedPrompter([]), channels=[0], weights_g=[0, 100, 200], divider=DIVIDER)


def test_bad_fsr_inputs():
    with pytest.raises(InputError, match="full scale"):
        calibrate_sensor(0, [0, 1, 2], [0, 500, 1023], DIVIDER)
    with pytest.raises(InputError, match="strictly increasing"):
        run_fsr_calibration(FsrBench(8000, 1), FsrBench(8000, 1), weights_g=[0, 200, 100])


def _crank_gap(pulse, open_gap=0.095, crank=0.026, mid=55.0, zero=520.0, k=0.092):
    a = math.radians(k * (pulse - zero))
    return open_gap - 2 * crank * (math.sin(a - math.radians(mid)) + math.sin(math.radians(mid)))


def test_servo_fit_recovers_a_crank_linkage(tmp_path):
    rng = np.random.default_rng(0)
    pulses = np.linspace(560, 1700, 9)
    samples = [ServoSample(float(p), _crank_gap(p) + rng.normal(0, 1e-4), angle_deg=0.092 * (p - 520)
                           + rng.normal(0, 0.3)) for p in pulses]
    cal = fit_servo(samples)
    assert cal.model.gap_kind == "crank"
    assert cal.model.deg_per_us == pytest.approx(0.092, rel=0.02)
    assert cal.rms_m < 2e-4
    for p in (600, 1000, 1500):
        assert float(cal.model.gap_m(p)) == pytest.approx(_crank_gap(p), abs=5e-4)
    fw = cal.firmware_angles(open_gap_m=0.09, min_gap_m=0.002)
    # The firmware's angle for the open gap gives that gap.
    assert float(cal.model.gap_at_angle_m(fw["open_angle_cdeg"] / 100)) == pytest.approx(0.09, abs=3e-4)
    assert float(cal.model.gap_at_angle_m(fw["max_servo_angle_cdeg"] / 100)) >= 0.002 - 1e-6
    path = cal.write(tmp_path / "servo.json")
    assert load_servo_calibration(path) == cal.model
    assert set(json.loads(path.read_text())["firmware"]) == {"open_angle_cdeg", "max_servo_angle_cdeg"}


def test_servo_rack_and_pinion_keeps_the_line():
    samples = [ServoSample(float(p), 0.1 - 0.0008 * 0.09 * (p - 500)) for p in np.linspace(600, 1600, 6)]
    cal = fit_servo(samples)
    assert cal.model.gap_kind == "linear"
    assert cal.model.m_per_deg == pytest.approx(0.0008, rel=1e-6)
    assert cal.model.mm_per_step(30.0) == pytest.approx(4.0, rel=1e-6)


def test_servo_bad_inputs():
    with pytest.raises(InputError, match="at least 4"):
        fit_servo([ServoSample(600, 0.09)] * 3)
    with pytest.raises(InputError, match="millimetres"):
        fit_servo([ServoSample(600 + 100 * i, 90.0 - i) for i in range(5)])
