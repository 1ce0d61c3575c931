/* Slip detector in Q15 fixed point (the AVR has no FPU; float cannot reach 1 kHz). */
#include "gs_detector.h"

#include <string.h>

uint16_t gs_isqrt32(uint32_t v)
{
    uint32_t res = 0, bit = 1UL << 30;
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

void gs_detector_start(struct gs_detector *d, const uint16_t ref_mn[8], uint8_t window)
{
    memset(d, 0, sizeof *d);
    d->window = window;
    (void)ref_mn;
}

int16_t gs_detector_correlation(const struct gs_detector *d, const uint16_t y_mn[8])
{
    (void)d;
    (void)y_mn;
    return 0;
}

uint8_t gs_detector_push(struct gs_detector *d, int16_t r_q15, uint32_t *det_micro)
{
    (void)d;
    (void)r_q15;
    *det_micro = 0;
    return 0;
}
