"""The AVR-fast arithmetic of the C core against exact arithmetic and the Python reference, on generated input."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripsense.firmware_sim.native import NativeCore
from gripsense.slip.calibration import adc_to_mn

SETTINGS = settings(max_examples=500, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def native():
    with NativeCore() as n:
        yield n


@SETTINGS
@given(st.integers(1, 0xFFFF), st.integers(0, 0xFFFF), st.integers(0, 0xFFFF))
def test_sixteen_bit_quotient_division_is_exact(native, den, quotient, remainder):
    num = quotient * den + remainder % den        # any numerator whose quotient fits 16 bits
    assert native.one(f"udiv {num} {den}") == ["udiv", str(num // den), str(num // den)]


tables = st.tuples(
    st.lists(st.integers(0, 1023), min_size=16, max_size=16, unique=True).map(sorted),
    st.lists(st.integers(0, 65535), min_size=16, max_size=16).map(sorted),
)


@SETTINGS
@given(tables, st.lists(st.integers(0, 1023), min_size=1, max_size=40), st.integers(0, 3))
def test_fast_calibration_equals_the_reference_formula(native, table, readings, walk):
    knots, forces = table
    if walk:   # readings that wander a few counts, as a held sensor's do: the caches are exercised
        readings = [min(1023, max(0, readings[0] + sum(((r % 7) - 3) for r in readings[:i]))) for i in
                    range(len(readings))]
    line = native.one("calib " + " ".join(map(str, knots + forces + readings)))
    assert [int(x) for x in line[1:]] == [adc_to_mn(knots, forces, a) for a in readings]


def _a_min(threshold: int, window: int) -> int:
    """The smallest |bin 1| whose determinant exceeds the threshold, by search in the reference."""
    from gripsense.slip.detector import determinant_micro
    a = threshold * window * 256 // 15625
    while determinant_micro(a, 0, window) <= threshold:
        a += 1
    return a


@pytest.mark.parametrize("window", [4, 8, 61, 64])
@pytest.mark.parametrize("threshold", [1, 4999, 5000, 5001, 123457, 1000000])
def test_threshold_test_without_the_square_root_is_exact_at_its_boundary(native, window, threshold):
    """The C core decides D > threshold by comparing re^2 + im^2 with a_min^2 (no square root per
    sample); on the boundary itself (a perfect square) and one below it, it must agree with D."""
    from gripsense.slip.detector import determinant_micro
    a = _a_min(threshold, window)
    for re, im in ((a, 0), (0, -a), (a - 1, 0), (-(a - 1), 0)):
        d = determinant_micro(re, im, window)
        assert native.one(f"above {re} {im} {window} {threshold}") == ["above", str(int(d > threshold)), str(d)]


@SETTINGS
@given(st.one_of(st.integers(-32767, 32767), st.integers(-64 * 32767, 64 * 32767)),   # the fast path and the rest
       st.one_of(st.integers(-32767, 32767), st.integers(-64 * 32767, 64 * 32767)), st.integers(4, 64),
       st.one_of(st.integers(1, 20000), st.integers(1, 1000000)))
def test_threshold_test_without_the_square_root_equals_the_determinant(native, re, im, window, threshold):
    from gripsense.slip.detector import determinant_micro
    d = determinant_micro(re, im, window)
    assert native.one(f"above {re} {im} {window} {threshold}") == ["above", str(int(d > threshold)), str(d)]
