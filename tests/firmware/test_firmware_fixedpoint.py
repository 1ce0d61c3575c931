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
