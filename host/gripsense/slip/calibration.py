"""FSR calibration: the per-sensor 16-knot piecewise-linear table from ADC counts to millinewtons.

This is the table of the protocol's fsr_calibration_set message. The conversion is integer-only
and rounds exactly as firmware/BEHAVIOUR.md section 2 specifies, so the C core agrees to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass

from gripsense.errors import InputError
from gripsense.protocol import generated as g

KNOTS = g.CALIBRATION_KNOTS
ADC_MAX = 1023

# The default table, used by every channel after reset until a table is set. It inverts the
# nominal sensor chain of gripsense.emulator.sensors (FSR 400 with R = 8 kOhm*N / F, a 4.7 kOhm
# divider resistor to ground, 5 V = AREF, 10-bit ADC): F = 1.702 N * v / (1 - v), v = (adc+0.5)/1024,
# rounded to mN. Literal, so the C default is a copy and not a float recomputation on the AVR.
DEFAULT_ADC_KNOTS = (0, 60, 107, 160, 220, 290, 370, 450, 530, 610, 690, 760, 830, 890, 940, 980)
DEFAULT_FORCE_MN = (0, 107, 200, 316, 467, 674, 965, 1337, 1830, 2513, 3524, 4912, 7305, 11353,
                    19170, 38363)


@dataclass(frozen=True)
class FsrCalibration:
    """One sensor's table: adc_counts strictly increasing (<= 1023), force_mn non-decreasing (<= 65535)."""

    adc_counts: tuple[int, ...] = DEFAULT_ADC_KNOTS
    force_mn: tuple[int, ...] = DEFAULT_FORCE_MN

    def __post_init__(self):
        problem = table_problem(self.adc_counts, self.force_mn)
        if problem is not None:
            raise InputError(f"FSR calibration table invalid: {problem[1]}")

    def to_mn(self, adc: int) -> int:
        """Force in mN for one ADC reading (see adc_to_mn)."""
        return adc_to_mn(self.adc_counts, self.force_mn, adc)

    def to_dict(self) -> dict:
        return {"adc_counts": list(self.adc_counts), "force_mn": list(self.force_mn)}


def table_problem(adc_counts, force_mn) -> tuple[int, str] | None:
    """None if the table is valid, else (field index as in fsr_calibration_set, reason).

    Field indices follow the message: 1 = adc_counts, 2 = force_mn (0 = channel is checked by the caller).
    """
    if len(adc_counts) != KNOTS:
        return 1, f"adc_counts has {len(adc_counts)} knots, need {KNOTS}"
    if len(force_mn) != KNOTS:
        return 2, f"force_mn has {len(force_mn)} knots, need {KNOTS}"
    if any(not 0 <= a <= ADC_MAX for a in adc_counts):
        return 1, f"adc_counts must lie in 0..{ADC_MAX}"
    if any(b <= a for a, b in zip(adc_counts, adc_counts[1:])):
        return 1, "adc_counts must be strictly increasing"
    if any(not 0 <= f <= 0xFFFF for f in force_mn):
        return 2, "force_mn must lie in 0..65535"
    if any(b < a for a, b in zip(force_mn, force_mn[1:])):
        return 2, "force_mn must be non-decreasing"
    return None


def adc_to_mn(adc_counts, force_mn, adc: int) -> int:
    """Piecewise-linear interpolation in unsigned 32-bit integers, rounding down.

    adc <= knot[0] -> force[0]; adc >= knot[15] -> force[15]; otherwise with i the last knot
    with knot[i] <= adc: force[i] + (force[i+1]-force[i]) * (adc-knot[i]) // (knot[i+1]-knot[i]).
    The product is at most 65535 * 1022 < 2**26, so it fits uint32_t.
    """
    if adc <= adc_counts[0]:
        return force_mn[0]
    if adc >= adc_counts[-1]:
        return force_mn[-1]
    i = 0
    while adc_counts[i + 1] <= adc:  # linear search: 15 compares worst case, what the C does too
        i += 1
    span = adc_counts[i + 1] - adc_counts[i]
    return force_mn[i] + ((force_mn[i + 1] - force_mn[i]) * (adc - adc_counts[i])) // span
