"""The reference slip detector: Pearson in Q15, window determinant, threshold and degenerate inputs."""

import math

import numpy as np
from hypothesis import given, strategies as st

from gripsense.slip.calibration import DEFAULT_ADC_KNOTS, DEFAULT_FORCE_MN, FsrCalibration, adc_to_mn
from gripsense.slip.detector import (SlipDetector, magnitude, normalise, pearson_q15, reference_unit,
                                     window_determinant)
from gripsense.slip.fixedpoint import QUARTER_SINE_Q15, cos1024, div_trunc, shr_floor, shr_trunc, sin1024

forces = st.lists(st.integers(0, 65535), min_size=8, max_size=8)


def test_quarter_sine_table_is_rounded_sine():
    for i, q in enumerate(QUARTER_SINE_Q15):
        assert q == math.floor(32767 * math.sin(math.pi * i / 512) + 0.5)
    for p in range(0, 1024, 7):
        assert abs(sin1024(p) / 32767 - math.sin(2 * math.pi * p / 1024)) < 2e-5
        assert abs(cos1024(p) / 32767 - math.cos(2 * math.pi * p / 1024)) < 2e-5


def test_rounding_helpers_match_c_semantics():
    assert div_trunc(-7, 2) == -3 and div_trunc(7, 2) == 3
    assert shr_floor(-1, 15) == -1 and shr_floor(-32768, 15) == -1 and shr_floor(-32769, 15) == -2
    assert shr_trunc(-5, 1) == -2 and shr_trunc(5, 1) == 2


@given(forces)
def test_normalise_range(v):
    from gripsense.slip.detector import centre
    d = normalise(centre(v))
    if d is None:
        assert len(set(v)) == 1
    else:
        assert (1 << 13) <= max(abs(x) for x in d) < (1 << 14)
        assert sum(x * x for x in d) < (1 << 31)


@given(forces, forces)
def test_pearson_matches_float_within_q15_precision(x, y):
    u = reference_unit(x)
    if u is None:
        assert len(set(x)) == 1
        return
    r = pearson_q15(u, y)
    assert -32767 <= r <= 32767
    if len(set(y)) == 1:
        assert r == 0
    else:
        exact = float(np.corrcoef(np.array(x, float), np.array(y, float))[0, 1])
        assert abs(r / 32768 - exact) < 4e-4


@given(forces, st.integers(2, 300))
def test_uniform_scaling_keeps_r_at_one(x, percent):
    u = reference_unit(x)
    if u is None:
        return
    y = [min(65535, v * percent // 100) for v in x]
    if max(x) * percent // 100 > 65535 or len(set(y)) == 1:
        return
    # integer counts: flooring moves each value up to 1 count, no longer a uniform scaling where
    # that is a large part of the spread ([0]*6 + [1, 7] at 15 % gives [0]*7 + [1], r = 0.99)
    if max(y) - min(y) < 100:
        return
    assert pearson_q15(u, y) > 32768 * 0.995


def test_uniform_scaling_never_triggers():
    x = [400, 260, 120, 50, 380, 250, 110, 40]
    det = SlipDetector()
    assert det.capture(x, 16)
    worst = 0
    for k in range(16 * 40):
        scale = 100 + k // 2          # forces grow steadily to 4x, like a compensation
        d = det.update([v * scale // 100 for v in x])
        if d is not None:
            worst = max(worst, d)
    assert worst < 500                # an order of magnitude below the paper's 5000


def test_shifting_pattern_triggers():
    x = [400, 260, 120, 50, 380, 250, 110, 40]
    det = SlipDetector()
    det.capture(x, 16)
    produced = []
    for k in range(64):
        # the pressure centre moves by one sensor pitch over 64 ms (a slip of ~12 mm in 64 ms)
        shift = k / 64
        y = [int(round(x[i] * (1 - shift) + x[(i + 1) % 4 + 4 * (i // 4)] * shift)) for i in range(8)]
        d = det.update(y)
        if d is not None:
            produced.append(d)
    assert len(produced) == 64 - 16 + 1      # one at every r value once 16 exist
    assert max(produced) > 5000


def test_sinusoid_amplitude_is_the_determinant():
    for n in (4, 16, 64):
        for amp in (0.004, 0.005, 0.006, 0.05):
            r = [int(round(32767 * (0.9 + amp * math.sin(2 * math.pi * i / n)))) for i in range(n)]
            d = window_determinant(r)
            assert abs(d - amp * 1e6) <= 0.02 * amp * 1e6 + 70, (n, amp, d)


def test_constant_window_is_exactly_zero():
    assert window_determinant([7] * 16) == 0
    assert window_determinant([32767] * 64) == 0
    assert window_determinant([0] * 8 + [32767] * 8) > 100000


def test_zero_variance_reference_is_retried():
    det = SlipDetector()
    assert not det.capture([500] * 8, 16)
    assert det.update([500] * 8) is None
    assert det.capture([500, 400] * 4, 16)


def test_magnitude_is_floor_of_hypot():
    for re, im in [(0, 0), (3, 4), (-70000, 1), (2 ** 21, -2 ** 21), (40000, 30000)]:
        a = magnitude(re, im)
        assert a <= math.hypot(re, im) + 1e-9
        assert math.hypot(re, im) - a < 2 ** (1 + max(0, int(math.log2(max(abs(re), abs(im), 1))) - 14))


@given(st.integers(0, 1023))
def test_default_calibration_is_monotone_and_exact_at_knots(adc):
    cal = FsrCalibration()
    assert cal.to_mn(adc) <= cal.to_mn(min(adc + 1, 1023))
    for k, f in zip(DEFAULT_ADC_KNOTS, DEFAULT_FORCE_MN):
        assert adc_to_mn(DEFAULT_ADC_KNOTS, DEFAULT_FORCE_MN, k) == f


def test_calibration_interpolation_rounds_down():
    knots = tuple(range(0, 160, 10))
    mn = tuple(range(0, 48, 3))
    assert adc_to_mn(knots, mn, 5) == 1        # 1.5 -> 1
    assert adc_to_mn(knots, mn, 200) == 45     # above the last knot: clamp


def test_decision_at_the_threshold_is_strictly_greater():
    from gripsense.slip.grip import GripCore
    base = [540, 360, 180, 90, 510, 330, 168, 72]

    def adc(t):
        k = min(1.0, max(0, t - 5) / 16)   # one window in which the pattern shifts halfway
        return [int(base[i] * (1 - 0.3 * k) + base[(i + 1) % 8] * 0.3 * k) for i in range(8)] + [512]

    def first_determinant_and_slip(threshold):
        core = GripCore()
        core.config["slip_threshold_micro"] = threshold
        core.handle("grip_close", {})
        core.step(adc(0))                      # contact at sample 0 (these counts exceed 0.4 N)
        for _ in range(16):
            res = core.step(adc(core.t))
        assert res.determinant is not None
        return res.determinant, any(e.kind.name == "SLIP_DETECTED" for e in res.events)

    d, _ = first_determinant_and_slip(1_000_000)
    assert d > 1000
    assert first_determinant_and_slip(d) == (d, False)
    assert first_determinant_and_slip(d - 1) == (d, True)


def test_a_dead_sensor_does_not_blind_the_detector():
    x = [400, 260, 0, 50, 380, 250, 110, 40]          # channel 2 reads nothing
    det = SlipDetector()
    det.capture(x, 16)
    steady = [det.update([v * 3 // 2 for v in x]) for _ in range(64)]
    assert max(d for d in steady if d is not None) < 500
    moved = []
    for k in range(64):
        s = k / 64
        moved.append(det.update([0 if i == 2 else int(x[i] * (1 - s) + x[(i + 1) % 8] * s) for i in range(8)]))
    assert max(d for d in moved if d is not None) > 5000
