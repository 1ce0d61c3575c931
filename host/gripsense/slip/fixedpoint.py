"""Integer arithmetic of the firmware (Q15 fixed point, 32-bit), written so that C can mirror it to the bit.

Every helper states how it rounds. The C core must implement exactly these; firmware/BEHAVIOUR.md
gives the C expression for each. Nothing here uses floating point or 64-bit intermediates beyond
what the asserts prove fits in 32 bits.
"""

from __future__ import annotations

import math

Q15_ONE = 32768          # 1.0 in Q15 (not representable in int16; r is clamped to Q15_MAX)
Q15_MAX = 32767
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
UINT32_MAX = (1 << 32) - 1

# Quarter-wave sine table: QUARTER_SINE_Q15[i] = round(32767 * sin(pi/2 * i/256)), i = 0..256.
# Literal so that the C table (PROGMEM, 514 bytes) is a copy, not a recomputation in AVR float.
QUARTER_SINE_Q15 = (
    0, 201, 402, 603, 804, 1005, 1206, 1407, 1608, 1809, 2009, 2210,
    2410, 2611, 2811, 3012, 3212, 3412, 3612, 3811, 4011, 4210, 4410, 4609,
    4808, 5007, 5205, 5404, 5602, 5800, 5998, 6195, 6393, 6590, 6786, 6983,
    7179, 7375, 7571, 7767, 7962, 8157, 8351, 8545, 8739, 8933, 9126, 9319,
    9512, 9704, 9896, 10087, 10278, 10469, 10659, 10849, 11039, 11228, 11417, 11605,
    11793, 11980, 12167, 12353, 12539, 12725, 12910, 13094, 13279, 13462, 13645, 13828,
    14010, 14191, 14372, 14553, 14732, 14912, 15090, 15269, 15446, 15623, 15800, 15976,
    16151, 16325, 16499, 16673, 16846, 17018, 17189, 17360, 17530, 17700, 17869, 18037,
    18204, 18371, 18537, 18703, 18868, 19032, 19195, 19357, 19519, 19680, 19841, 20000,
    20159, 20317, 20475, 20631, 20787, 20942, 21096, 21250, 21403, 21554, 21705, 21856,
    22005, 22154, 22301, 22448, 22594, 22739, 22884, 23027, 23170, 23311, 23452, 23592,
    23731, 23870, 24007, 24143, 24279, 24413, 24547, 24680, 24811, 24942, 25072, 25201,
    25329, 25456, 25582, 25708, 25832, 25955, 26077, 26198, 26319, 26438, 26556, 26674,
    26790, 26905, 27019, 27133, 27245, 27356, 27466, 27575, 27683, 27790, 27896, 28001,
    28105, 28208, 28310, 28411, 28510, 28609, 28706, 28803, 28898, 28992, 29085, 29177,
    29268, 29358, 29447, 29534, 29621, 29706, 29791, 29874, 29956, 30037, 30117, 30195,
    30273, 30349, 30424, 30498, 30571, 30643, 30714, 30783, 30852, 30919, 30985, 31050,
    31113, 31176, 31237, 31297, 31356, 31414, 31470, 31526, 31580, 31633, 31685, 31736,
    31785, 31833, 31880, 31926, 31971, 32014, 32057, 32098, 32137, 32176, 32213, 32250,
    32285, 32318, 32351, 32382, 32412, 32441, 32469, 32495, 32521, 32545, 32567, 32589,
    32609, 32628, 32646, 32663, 32678, 32692, 32705, 32717, 32728, 32737, 32745, 32752,
    32757, 32761, 32765, 32766, 32767,
)
assert len(QUARTER_SINE_Q15) == 257


def isqrt_u32(x: int) -> int:
    """floor(sqrt(x)) for 0 <= x < 2**32 (C: the bitwise digit-by-digit integer square root)."""
    assert 0 <= x <= UINT32_MAX, x
    return math.isqrt(x)


def div_trunc(a: int, b: int) -> int:
    """a / b rounded toward zero, as C99 integer division does (b > 0 here)."""
    assert b > 0
    q = abs(a) // b
    return q if a >= 0 else -q


def shr_floor(x: int, n: int) -> int:
    """floor(x / 2**n): an arithmetic shift right. C: x >= 0 ? x >> n : ~((~x) >> n)."""
    return x >> n  # Python's >> on negative ints is floor division by 2**n


def shr_trunc(x: int, n: int) -> int:
    """x / 2**n rounded toward zero: the magnitude shifted, the sign kept."""
    return (abs(x) >> n) if x >= 0 else -(abs(x) >> n)


def clamp(x: int, lo: int, hi: int) -> int:
    return lo if x < lo else hi if x > hi else x


def sin1024(p: int) -> int:
    """sin(2*pi*p/1024) in Q15 (-32767..32767) from the quarter-wave table, p in 0..1023."""
    assert 0 <= p < 1024
    quadrant, i = p >> 8, p & 255
    if quadrant == 0:
        return QUARTER_SINE_Q15[i]
    if quadrant == 1:
        return QUARTER_SINE_Q15[256 - i]
    if quadrant == 2:
        return -QUARTER_SINE_Q15[i]
    return -QUARTER_SINE_Q15[256 - i]


def cos1024(p: int) -> int:
    """cos(2*pi*p/1024) in Q15, as sin1024((p + 256) mod 1024)."""
    return sin1024((p + 256) & 1023)


def check_i32(x: int) -> int:
    """Assert that an intermediate fits a C int32_t (the reference proves its own bounds)."""
    assert INT32_MIN <= x <= INT32_MAX, x
    return x
