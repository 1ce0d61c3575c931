/* The slip detector (firmware/BEHAVIOUR.md section 3), bit-exact with host/gripsense/slip/detector.py. */
#ifndef GS_DETECTOR_H
#define GS_DETECTOR_H

#include <stdint.h>

/* One open window: the incremental bin-1 sum over its r values so far (3.5). */
struct gs_window {
    int32_t re, im;      /* bin-1 accumulators */
    int16_t first;       /* the window's first r */
    uint8_t n;           /* r values taken so far; 0 = the slot is free */
    uint8_t phase_rem;   /* (n * 1024) mod N */
    uint16_t phase;      /* floor(n * 1024 / N) for the next r */
};

/* Windows overlap: one starts every hop = max(1, N / 2) r values, so at most floor((N - 1) / hop) + 1 <= 3
   are open (N >= 4). */
#define GS_DETECTOR_SLOTS 3

struct gs_detector {
    int16_t u[8];        /* the reference X as a Q15 unit vector (3.3) */
    uint8_t has_ref;     /* 0 until a capture with non-zero variance */
    uint8_t window;      /* N, latched at the capture */
    uint8_t hop;         /* r values between window starts, max(1, N / 2) */
    uint8_t to_start;    /* r values until the next window starts (0: this one) */
    int16_t r_q15;       /* latest r (0 before any) */
    uint32_t last_det;   /* latest determinant in millionths (0 before any) */
    uint16_t phase_whole;
    uint8_t phase_part;  /* 1024 = phase_whole * N + phase_part */
    struct gs_window win[GS_DETECTOR_SLOTS];
};

void gs_detector_clear(struct gs_detector *det);
/* Takes x as the reference; 0 (and no reference) when all eight forces are equal. */
uint8_t gs_detector_capture(struct gs_detector *det, const uint16_t x_mn[8], uint8_t window);
/* Pearson r of y with the reference, Q15, -32767..32767 (0 for zero variance). */
int16_t gs_detector_pearson(const struct gs_detector *det, const uint16_t y_mn[8]);
/* Feeds one sample; returns 1 and the determinant (millionths) when a window completes (at most one a sample). */
uint8_t gs_detector_update(struct gs_detector *det, const uint16_t y_mn[8], uint32_t *d_micro);
/* (2/N) |re + i im| / 32768 in millionths (3.5). */
uint32_t gs_detector_determinant(int32_t re, int32_t im, uint8_t window);
uint16_t gs_isqrt32(uint32_t v);

#endif
