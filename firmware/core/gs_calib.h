/* Per-sensor ADC-to-force calibration: piecewise-linear over 16 knots, in mN. */
#ifndef GS_CALIB_H
#define GS_CALIB_H

#include <stdint.h>

#include "gs_protocol.h"

struct gs_calib_table {
    uint16_t adc[GS_CALIBRATION_KNOTS];   /* counts, strictly increasing, <= 1023 */
    uint16_t force_mn[GS_CALIBRATION_KNOTS]; /* non-decreasing */
};

struct gs_calib {
    struct gs_calib_table ch[GS_FSR_CHANNELS];
};

/* 0 when valid, else 1 + the index of the offending field of fsr_calibration_set (1 = adc_counts, 2 = force_mn). */
uint8_t gs_calib_check(const struct gs_calib_table *t);
void gs_calib_defaults(struct gs_calib *c);
/* Force in mN for one ADC reading; clamps below the first and above the last knot. */
uint16_t gs_calib_force(const struct gs_calib_table *t, uint16_t adc);

#endif
