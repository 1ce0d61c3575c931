/* Slip detector (firmware/BEHAVIOUR.md section 3): Pearson r in Q15, |DFT bin 1| of the last N r values. */
#include "gs_detector.h"

#include <stddef.h>
#include <string.h>

#include "gs_fixed.h"

#define NORM_HIGH ((int32_t)1 << 14)

/* round(32767 sin(pi/2 i/256)), i = 0..256: a copy of QUARTER_SINE_Q15 in host/gripsense/slip/fixedpoint.py. */
static const int16_t quarter_sine[257] GS_ROM = {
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
};

static int16_t sin1024(uint16_t p)
{
    uint8_t q = (uint8_t)(p >> 8);
    uint16_t i = p & 255;
    int16_t v = gs_rom_i16(&quarter_sine[(q & 1) ? 256 - i : i]);
    return q >= 2 ? (int16_t)-v : v;
}

static int16_t cos1024(uint16_t p)
{
    return sin1024((uint16_t)((p + 256) & 1023));
}

uint16_t gs_isqrt32(uint32_t v)
{
    uint32_t res = 0, bit = (uint32_t)1 << 30;
    while (bit > v)
        bit >>= 2;
    while (bit) {
        if (v >= res + bit) {
            v -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return (uint16_t)res;
}

static int32_t clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

/* centre, then normalise (3.2) into d; returns 0 for zero variance. Sums and centred values fit 24 bits:
   s <= 8 * 65535 < 2^23 and |8 v - s| < 2^22. */
static uint8_t centred(const uint16_t v[8], int16_t d[8])
{
    gs_i24 s = 0, m = 0, c[8];
    for (uint8_t i = 0; i < 8; i++)
        s += v[i];
    for (uint8_t i = 0; i < 8; i++) {
        c[i] = (gs_i24)((gs_i24)v[i] * 8 - s);
        gs_i24 a = c[i] < 0 ? -c[i] : c[i];
        if (a > m)
            m = a;
    }
    if (m == 0)
        return 0;
    /* The shift counts are found by shifting one step at a time: a variable shift is a loop on the AVR. */
    if (m >= NORM_HIGH) {
        uint8_t k = 0;
        for (gs_i24 mm = m; mm >= NORM_HIGH; mm >>= 1)
            k++;
        for (uint8_t i = 0; i < 8; i++)
            d[i] = (int16_t)(c[i] >= 0 ? c[i] >> k : -((-c[i]) >> k));   /* truncation toward zero */
    } else {
        uint8_t k = 0;
        for (int16_t mm = (int16_t)(m << 1); mm < NORM_HIGH; mm = (int16_t)(mm << 1))
            k++;
        /* |c| < 2^14 here: 16-bit from now on. c * 2^k, as a shift of the magnitude (never a left shift
           of a negative). */
        for (uint8_t i = 0; i < 8; i++) {
            int16_t x = (int16_t)c[i];
            d[i] = (int16_t)(x >= 0 ? (x << k) : -((-x) << k));
        }
    }
    return 1;
}

static uint32_t sum_squares(const int16_t d[8])
{
    uint32_t s = 0;
    for (uint8_t i = 0; i < 8; i++)
        s += (uint32_t)((int32_t)d[i] * d[i]);
    return s;
}

void gs_detector_clear(struct gs_detector *det)
{
    /* not the term rings: an r's slot is read only once it has been written since the capture
       (filled == N), and clearing 256 more bytes took the capture's pass past 1 ms on the AVR */
    memset(det, 0, offsetof(struct gs_detector, term_re));
}

uint8_t gs_detector_capture(struct gs_detector *det, const uint16_t x_mn[8], uint8_t window)
{
    int16_t d[8];
    gs_detector_clear(det);
    det->window = window;
    det->phase_whole = (uint16_t)(1024u / window);   /* 1024 = whole N + part, for the phase steps */
    det->phase_part = (uint8_t)(1024u % window);
    if (!centred(x_mn, d))
        return 0;
    int32_t sx = gs_isqrt32(sum_squares(d));
    for (uint8_t i = 0; i < 8; i++)
        det->u[i] = (int16_t)(((int32_t)d[i] * 32768) / sx);
    det->has_ref = 1;
    return 1;
}

int16_t gs_detector_pearson(const struct gs_detector *det, const uint16_t y_mn[8])
{
    int16_t e[8];
    if (!centred(y_mn, e))
        return 0;
    int32_t sy = gs_isqrt32(sum_squares(e));
    int32_t p = 0;
    for (uint8_t i = 0; i < 8; i++)
        p += (int32_t)det->u[i] * e[i];
    /* |p| <= |u| |e| <= 32768 sy (+ rounding), so |p| / sy < 2^16: the fast division applies; C's `/`
       truncates toward zero, which is the magnitude's floor with the sign put back. */
    uint32_t mag = (uint32_t)(p < 0 ? -p : p);
    int32_t q = gs_udiv_q16(mag, (uint16_t)sy);
    return (int16_t)clamp32(p < 0 ? -q : q, -32767, 32767);
}

/* floor((a b + 2^14) / 2^15) for |a|, |b| <= 32767: a 16 x 16 product, not avr-gcc's 32 x 32 one, and
   the shift by 15 taken as bits 15..30 of the sum's two's complement (bytes 2-3 shifted once, and bit
   15): a 15-step shift is a loop of 15 four-byte shifts on the AVR, run for every term of every open
   window. |result| <= 32767, so those 16 bits and their sign are the whole value. */
static int32_t q15_mul(int16_t a, int16_t b)
{
    uint32_t v = (uint32_t)((int32_t)a * b + 16384);
    uint16_t q = (uint16_t)(((uint16_t)(v >> 16) << 1) | ((uint16_t)v >> 15));
    return (q & 0x8000u) ? -(int32_t)(uint16_t)(~q + 1u) : (int32_t)q;
}

uint32_t gs_detector_determinant(int32_t re, int32_t im, uint8_t window)
{
    uint32_t x = (uint32_t)(re < 0 ? -re : re), y = (uint32_t)(im < 0 ? -im : im);
    uint32_t m = x > y ? x : y;
    uint8_t k = 0;
    while ((m >> k) >= ((uint32_t)1 << 15))
        k++;
    x >>= k;
    y >>= k;
    uint32_t a = (uint32_t)gs_isqrt32(x * x + y * y) << k;
    uint32_t d = 61 * a + ((9 * a) >> 8);
    /* the same floor without a 32-bit division at the default N = 8 (and every power of two): a
       determinant is computed at every sample */
    if ((window & (window - 1)) == 0) {
        while (window >>= 1)
            d >>= 1;
        return d;
    }
    return d / window;
}

/* The next r's position: pos + 1 mod N, and its phase floor(pos * 1024 / N) without a division. */
static void advance(struct gs_detector *det)
{
    if (++det->pos == det->window) {
        det->pos = 0;
        det->phase = 0;
        det->phase_rem = 0;
        return;
    }
    det->phase = (uint16_t)(det->phase + det->phase_whole);
    det->phase_rem = (uint8_t)(det->phase_rem + det->phase_part);
    if (det->phase_rem >= det->window) {
        det->phase_rem = (uint8_t)(det->phase_rem - det->window);
        det->phase++;
    }
}

uint8_t gs_detector_update(struct gs_detector *det, const uint16_t y_mn[8])
{
    if (!det->has_ref)
        return 0;
    int16_t r = gs_detector_pearson(det, y_mn);
    det->r_q15 = r;
    if (det->filled == 0)
        det->r_ref = r;
    int16_t x = (int16_t)clamp32((int32_t)r - det->r_ref, -32767, 32767);
    /* add this r's terms and take out those of the r N values old, which had the same twiddle:
       exact, so the sums never drift */
    uint8_t i = det->pos;
    int16_t tr = (int16_t)q15_mul(x, cos1024(det->phase)), ti = (int16_t)q15_mul(x, sin1024(det->phase));
    uint8_t full = det->filled == det->window;   /* the slot holds the r N values old */
    det->re += (int32_t)tr - (full ? det->term_re[i] : 0);
    det->im += (int32_t)ti - (full ? det->term_im[i] : 0);
    det->term_re[i] = tr;
    det->term_im[i] = ti;
    advance(det);
    return full || ++det->filled == det->window;
}

uint32_t gs_detector_value(const struct gs_detector *det)
{
    return det->filled == det->window && det->window ? gs_detector_determinant(det->re, det->im, det->window) : 0;
}

/* The smallest a (|bin 1|, 3.5) whose determinant exceeds t: D(a) = floor((61 a + (9 a >> 8)) / N)
   = floor(15625 a / (256 N)), so D(a) > t iff a >= ceil(256 (t + 1) N / 15625), taken as
   q = (t + 1) N = 15625 h + l and 256 h + ceil(256 l / 15625) to stay in 32 bits. */
static uint32_t a_min_for(uint32_t t, uint8_t window)
{
    uint32_t q = (t + 1) * window, h = q / 15625, l = q % 15625;
    return 256 * h + (256 * l + 15624) / 15625;
}

uint8_t gs_detector_above(struct gs_detector *det, uint32_t threshold)
{
    if (det->above_threshold != threshold) {   /* once per grip and threshold: two divisions */
        uint32_t a = a_min_for(threshold, det->window);
        det->a_min_sq = a > 46340 ? 0xFFFFFFFFu : a * a;
        det->above_threshold = threshold;
    }
    uint32_t x = (uint32_t)(det->re < 0 ? -det->re : det->re), y = (uint32_t)(det->im < 0 ? -det->im : det->im);
    if (x >= ((uint32_t)1 << 15) || y >= ((uint32_t)1 << 15))
        return gs_detector_value(det) > threshold;   /* the magnitude's shift k > 0: the full computation */
    /* k = 0: a = isqrt(s) >= a_min iff s >= a_min^2, and s < 2^31 never reaches the 0xFFFFFFFF marker */
    uint32_t s = (uint32_t)(uint16_t)x * (uint16_t)x + (uint32_t)(uint16_t)y * (uint16_t)y;
    return s >= det->a_min_sq;
}
