/* The slip detector (firmware/BEHAVIOUR.md section 3), bit-exact with host/gripsense/slip/detector.py. */
#ifndef GS_DETECTOR_H
#define GS_DETECTOR_H

#include <stdint.h>

#define GS_DETECTOR_MAX_WINDOW 64   /* correlation_window's maximum */

/* Bin 1 of the last N r values as two sliding sums (3.5): a determinant at every r value, O(1) each. */
struct gs_detector {
    int16_t u[8];        /* the reference X as a Q15 unit vector (3.3) */
    uint8_t has_ref;     /* 0 until a capture with non-zero variance */
    uint8_t window;      /* N, latched at the capture */
    uint8_t filled;      /* r values so far, up to N */
    uint8_t pos;         /* the next r's absolute index mod N */
    int16_t r_q15;       /* latest r (0 before any) */
    int16_t r_ref;       /* the first r after the capture: the series' offset */
    uint32_t above_threshold;   /* the threshold that a_min and a_min_sq are for (0: none yet) */
    uint32_t a_min_sq;   /* a_min squared (0xFFFFFFFF when beyond any x^2 + y^2 of 15-bit x, y) */
    int32_t re, im;      /* sum over the last N of the terms below */
    uint16_t phase;      /* floor(pos * 1024 / N) */
    uint8_t phase_rem;   /* (pos * 1024) mod N */
    uint16_t phase_whole;
    uint8_t phase_part;  /* 1024 = phase_whole * N + phase_part */
    /* each r's terms, by pos; last, so that gs_detector_clear can leave them (valid once filled == N) */
    int16_t term_re[GS_DETECTOR_MAX_WINDOW], term_im[GS_DETECTOR_MAX_WINDOW];
};

void gs_detector_clear(struct gs_detector *det);
/* Takes x as the reference; 0 (and no reference) when all eight forces are equal. */
uint8_t gs_detector_capture(struct gs_detector *det, const uint16_t x_mn[8], uint8_t window);
/* Pearson r of y with the reference, Q15, -32767..32767 (0 for zero variance). */
int16_t gs_detector_pearson(const struct gs_detector *det, const uint16_t y_mn[8]);
/* Feeds one sample; returns 1 once N r values exist: a determinant over the last N is then available. */
uint8_t gs_detector_update(struct gs_detector *det, const uint16_t y_mn[8]);
/* The latest determinant in millionths (0 before any): computed when asked, not at every sample. */
uint32_t gs_detector_value(const struct gs_detector *det);
/* Whether the latest determinant exceeds threshold (>= 1), without its square root in the usual case. */
uint8_t gs_detector_above(struct gs_detector *det, uint32_t threshold);
/* (2/N) |re + i im| / 32768 in millionths (3.5). */
uint32_t gs_detector_determinant(int32_t re, int32_t im, uint8_t window);
uint16_t gs_isqrt32(uint32_t v);

#endif
