/* The slip detector: Pearson r of each sample with the contact reference, DFT bin 1 over a window of r. */
#ifndef GS_DETECTOR_H
#define GS_DETECTOR_H

#include <stdint.h>

#define GS_DET_MAX_WINDOW 64

struct gs_detector {
    int16_t ref_c[8];       /* reference forces minus their mean (mN) */
    uint16_t ref_norm;      /* isqrt of the reference's sum of squares */
    int16_t r[GS_DET_MAX_WINDOW]; /* the last `window` correlations, Q15 */
    uint8_t window;
    uint8_t count;          /* correlations seen, saturating at window */
    uint8_t head;
};

void gs_detector_start(struct gs_detector *d, const uint16_t ref_mn[8], uint8_t window);
/* Pearson r of y with the reference, Q15. */
int16_t gs_detector_correlation(const struct gs_detector *d, const uint16_t y_mn[8]);
/* Adds r; returns 1 and the determinant in millionths once the window is full, else 0. */
uint8_t gs_detector_push(struct gs_detector *d, int16_t r_q15, uint32_t *det_micro);
uint16_t gs_isqrt32(uint32_t v);

#endif
