"""The slip detector of firmware/BEHAVIOUR.md section 3: Pearson r in Q15, then |DFT bin 1| per window.

Paper (Chang & Chen 2024, eq. 4, after Cheng et al.): X = the force vector at the end of stage 1,
Y = each new sample, r = Pearson(X, Y); the amplitude of the first frequency component of the
r series is the slip determinant; slip when it exceeds 0.005. Here in integers, bit-exact with C:

- centre: d_i = 8*v_i - sum(v) (exact), then scale so that max|d_i| lies in [2**13, 2**14);
- the reference becomes a Q15 unit vector u_i = trunc(d_i * 32768 / isqrt(sum d**2)) once;
- per sample r = trunc(sum(u_i * e_i) / isqrt(sum e**2)), clamped to +-32767 (Q15);
- windows of the last N r values, one every hop(N) = max(1, N // 2) r values once N exist (they
  overlap); bin 1 of (r_n - r_0) with Q15 twiddles, r_0 the window's oldest r;
- determinant in millionths = (2/N) * |bin 1| / 32768 * 1e6, computed as (61a + (9a >> 8)) / N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gripsense.slip.fixedpoint import (Q15_MAX, check_i32, clamp, cos1024, div_trunc, isqrt_u32,
                                       shr_floor, shr_trunc, sin1024)

CHANNELS = 8
NORM_HIGH = 1 << 14   # centred values are scaled so that max|d| < 2**14 ...
NORM_LOW = 1 << 13    # ... and >= 2**13 (unless all are zero)


def centre(v) -> list[int]:
    """d_i = 8*v_i - sum(v): 8 times the deviation from the mean, exact in int32 for v_i < 2**21."""
    total = sum(v)
    return [check_i32(CHANNELS * x - total) for x in v]


def normalise(d) -> list[int] | None:
    """Scale by a power of two so that max|d_i| is in [2**13, 2**14); None when all are zero.

    Down: the magnitude is shifted right and the sign kept (truncation toward zero). Up: each
    value is multiplied by 2**k (C: d * ((int32_t)1 << k), never a left shift of a negative).
    """
    m = max(abs(x) for x in d)
    if m == 0:
        return None
    if m >= NORM_HIGH:
        k = 0
        while (m >> k) >= NORM_HIGH:
            k += 1
        return [shr_trunc(x, k) for x in d]
    k = 0
    while (m << (k + 1)) < NORM_HIGH:
        k += 1
    return [x * (1 << k) for x in d]


def reference_unit(forces_mn) -> list[int] | None:
    """The reference X as a Q15 unit vector (int16 values), or None if X has zero variance."""
    d = normalise(centre(forces_mn))
    if d is None:
        return None
    sxx = sum(x * x for x in d)            # < 8 * 2**28 = 2**31: fits uint32_t
    sx = isqrt_u32(sxx)                    # >= 2**13
    u = [div_trunc(x * 32768, sx) for x in d]   # |x * 32768| < 2**29
    assert all(-32767 <= x <= 32767 for x in u)  # |d_i| <= sqrt(7/8 * sxx) + 8, far below sx
    return u


def pearson_q15(unit_x, forces_mn) -> int:
    """Pearson r of the reference (as reference_unit) and a sample, Q15 in -32767..32767.

    A sample with zero variance (all forces equal, e.g. all zero) gives r = 0.
    """
    e = normalise(centre(forces_mn))
    if e is None:
        return 0
    syy = sum(x * x for x in e)
    sy = isqrt_u32(syy)
    p = check_i32(sum(ux * ex for ux, ex in zip(unit_x, e)))   # |p| <= 32768 * sy < 2**30.5
    return clamp(div_trunc(p, sy), -Q15_MAX, Q15_MAX)


def twiddle(n: int, window: int) -> tuple[int, int]:
    """(cos, sin) in Q15 of 2*pi*n/window, via the phase p = floor(n * 1024 / window)."""
    p = (n * 1024) // window
    return cos1024(p), sin1024(p)


def q15_product(a: int, b: int) -> int:
    """round(a*b / 2**15) as floor((a*b + 2**14) / 2**15); |a|, |b| <= 32767 so a*b fits int32."""
    return shr_floor(check_i32(a * b + (1 << 14)), 15)


def magnitude(re: int, im: int) -> int:
    """|re + i*im| rounded down, in 32 bits: both shifted right by k until < 2**15, isqrt, << k."""
    x, y = abs(re), abs(im)
    m = max(x, y)
    k = 0
    while (m >> k) >= (1 << 15):
        k += 1
    x, y = x >> k, y >> k
    return isqrt_u32(x * x + y * y) << k


def determinant_micro(re: int, im: int, window: int) -> int:
    """(2/N) * |bin 1| / 32768 in millionths: (61*a + ((9*a) >> 8)) // N, as 2e6/32768 = 61 + 9/256."""
    a = magnitude(re, im)
    return (61 * a + ((9 * a) >> 8)) // window


def hop(window: int) -> int:
    """r values between two determinants: N // 2, so that a slip waits at most half a window for a
    decision (non-overlapping windows let a slip that starts just after a window's start wait up to 2N
    samples, and split its change over two windows). A hop of N // 4 decided the latency bench's slips
    earlier still (offline p95 16 ms against 19) but took the AVR's CPU share to 0.54 (limit 0.5)."""
    return max(1, window // 2)


def window_ends(count: int, window: int) -> bool:
    """Whether the count-th r value since the capture (1, 2, ...) completes a window."""
    return count >= window and (count - window) % hop(window) == 0


def window_determinant(r_values) -> int:
    """The determinant of one complete window of r values (Q15), as the detector computes it."""
    n_window = len(r_values)
    re = im = 0
    first = r_values[0]
    for n, r in enumerate(r_values):
        delta = clamp(r - first, -Q15_MAX, Q15_MAX)
        c, s = twiddle(n, n_window)
        re += q15_product(delta, c)
        im += q15_product(delta, s)
    return determinant_micro(re, im, n_window)


@dataclass
class SlipDetector:
    """Stateful detector of one grip: capture the reference, then feed one sample per call.

    `update` returns the new determinant (millionths) when a window completes, else None: over the
    last `window` r values, every hop(window) samples once that many exist. The window length is
    latched at capture; config changes apply at the next grip.
    """

    window: int = 16
    unit_x: list[int] | None = None
    r_q15: int = 0                 # latest r (0 before a reference exists)
    last_determinant: int = 0      # latest completed determinant (0 before the first)
    count: int = 0                 # r values since the capture
    _recent: list[int] = field(default_factory=list)   # the last `window` r values, oldest first
    determinants: int = field(default=0)  # completed windows since the capture

    @property
    def has_reference(self) -> bool:
        return self.unit_x is not None

    def capture(self, forces_mn, window: int) -> bool:
        """Take `forces_mn` as X; False (and no reference) when X has zero variance."""
        self.window = window
        self.unit_x = reference_unit(forces_mn)
        self.r_q15 = 0
        self.last_determinant = 0
        self.determinants = 0
        self.count = 0
        self._recent = []
        return self.unit_x is not None

    def update(self, forces_mn) -> int | None:
        """Feed one sample (after the capture sample); the determinant when a window completes."""
        if self.unit_x is None:
            return None
        r = pearson_q15(self.unit_x, forces_mn)
        self.r_q15 = r
        self._recent = (self._recent + [r])[-self.window:]
        self.count += 1
        if not window_ends(self.count, self.window):
            return None
        det = window_determinant(self._recent)
        self.last_determinant = det
        self.determinants += 1
        return det
