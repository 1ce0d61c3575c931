"""The slip detector of firmware/BEHAVIOUR.md section 3: Pearson r in Q15, then |DFT bin 1| per window.

Paper (Chang & Chen 2024, eq. 4, after Cheng et al.): X = the force vector at the end of stage 1,
Y = each new sample, r = Pearson(X, Y); the amplitude of the first frequency component of the
r series is the slip determinant; slip when it exceeds 0.005. Here in integers, bit-exact with C:

- centre: d_i = 8*v_i - sum(v) (exact), then scale so that max|d_i| lies in [2**13, 2**14);
- the reference becomes a Q15 unit vector u_i = trunc(d_i * 32768 / isqrt(sum d**2)) once;
- per sample r = trunc(sum(u_i * e_i) / isqrt(sum e**2)), clamped to +-32767 (Q15);
- a determinant at every r value once N exist, over the last N: bin 1 of x_n = r_n - r_ref (r_ref
  the first r after the capture) with the Q15 twiddle of the absolute index n mod N, kept as two
  sliding sums (add the new term, subtract the one N r values old: exact in integers, O(1));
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


def offset(r: int, r_ref: int) -> int:
    """x = r - r_ref, clamped to Q15: the grip's r series relative to its first r. Bin 1 ignores a
    constant only where the N twiddles sum to zero, which the Q15 table does for a power-of-two N
    (the default 8); the offset keeps what leaks for other N to |mean x| x |sum of twiddles|."""
    return clamp(r - r_ref, -Q15_MAX, Q15_MAX)


def term(x: int, index: int, window: int) -> tuple[int, int]:
    """The bin-1 terms of x at the absolute index: |bin 1| does not depend on where the window
    starts (exactly so only in real arithmetic), so the twiddle of index n is that of n mod N."""
    c, s = twiddle(index % window, window)
    return q15_product(x, c), q15_product(x, s)


def window_determinant(r_values, start: int = 0, r_ref: int | None = None) -> int:
    """The determinant over one window of r values (Q15) computed directly, O(N): `start` is the
    absolute index of r_values[0] since the capture and `r_ref` the grip's first r (default: the
    window's oldest, which with start 0 is the per-window DFT of the detector before hop 1)."""
    n_window = len(r_values)
    ref = r_values[0] if r_ref is None else r_ref
    re = im = 0
    for n, r in enumerate(r_values):
        c, s = term(offset(r, ref), start + n, n_window)
        re += c
        im += s
    return determinant_micro(re, im, n_window)


@dataclass
class SlidingBin1:
    """Bin 1 of the last `window` values as two sliding sums: each push adds the new value's terms
    and subtracts those of the value `window` pushes old (kept in rings, so no drift)."""

    window: int
    re: int = 0
    im: int = 0
    count: int = 0
    _ring: list[tuple[int, int]] = field(default_factory=list)

    def push(self, x: int) -> int | None:
        """Adds x; the determinant (millionths) once `window` values exist, else None."""
        if not self._ring:
            self._ring = [(0, 0)] * self.window
        i = self.count % self.window
        c, s = term(x, self.count, self.window)
        old_c, old_s = self._ring[i]
        self.re += c - old_c
        self.im += s - old_s
        self._ring[i] = (c, s)
        self.count += 1
        return determinant_micro(self.re, self.im, self.window) if self.count >= self.window else None


def determinant_series(r_values, window: int) -> list[int | None]:
    """The detector's determinant after each r of a grip (r_values[0] the first after the capture)."""
    if not r_values:
        return []
    sums = SlidingBin1(window)
    return [sums.push(offset(r, r_values[0])) for r in r_values]


@dataclass
class SlipDetector:
    """Stateful detector of one grip: capture the reference, then feed one sample per call.

    `update` returns the new determinant (millionths) over the last `window` r values at every r
    once that many exist, else None. The window length is latched at capture; config changes apply
    at the next grip.
    """

    window: int = 16
    unit_x: list[int] | None = None
    r_q15: int = 0                 # latest r (0 before a reference exists)
    last_determinant: int = 0      # latest completed determinant (0 before the first)
    count: int = 0                 # r values since the capture
    r_ref: int = 0                 # the first r after the capture: the series' offset
    _sums: SlidingBin1 = field(default_factory=lambda: SlidingBin1(16))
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
        self.r_ref = 0
        self._sums = SlidingBin1(window)
        return self.unit_x is not None

    def update(self, forces_mn) -> int | None:
        """Feed one sample (after the capture sample); the determinant when a window completes."""
        if self.unit_x is None:
            return None
        r = pearson_q15(self.unit_x, forces_mn)
        self.r_q15 = r
        if self.count == 0:
            self.r_ref = r
        self.count += 1
        det = self._sums.push(offset(r, self.r_ref))
        if det is None:
            return None
        self.last_determinant = det
        self.determinants += 1
        return det
