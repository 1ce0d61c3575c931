/* Per-sensor ADC-to-force calibration: piecewise-linear over 16 knots, in mN. */
#ifndef GS_CALIB_H
#define GS_CALIB_H

#include <stdint.h>

#include "gs_protocol.h"

struct gs_calib_table {
    uint16_t adc[GS_CALIBRATION_KNOTS];   /* counts, strictly increasing, <= 1023 */
    uint16_t force_mn[GS_CALIBRATION_KNOTS]; /* non-decreasing */
};

/* Per segment i, with span = k[i+1] - k[i] and df = f[i+1] - f[i] = whole * span + part: the conversion
   needs floor(part * x / span) only, done with a 16-bit reciprocal frac = floor(part * 2^16 / span) and one
   correction step; a 32-bit division would cost about 650 cycles per channel on the AVR. */
struct gs_calib_fast {
    uint16_t whole[GS_CALIBRATION_KNOTS - 1];
    uint16_t frac[GS_CALIBRATION_KNOTS - 1];
    uint8_t seg;   /* the segment of the previous reading: readings move little from sample to sample */
    /* Recent conversions, direct-mapped by the low four bits of the reading (tag 0xFFFF = empty): a held
       sensor's readings jitter among a few counts, so most samples are a lookup. */
    uint16_t tag[16], val[16];
};

struct gs_calib {
    struct gs_calib_table ch[GS_FSR_CHANNELS];
    struct gs_calib_fast fast[GS_FSR_CHANNELS];  /* derived from ch by gs_calib_prepare; not stored */
};

/* 0 when valid, else 1 + the index of the offending field of fsr_calibration_set (1 = adc_counts, 2 = force_mn). */
uint8_t gs_calib_check(const struct gs_calib_table *t);
void gs_calib_defaults(struct gs_calib *c);
/* Recompute fast[ch] after ch[ch] changed. */
void gs_calib_prepare(struct gs_calib *c, uint8_t ch);
/* Force in mN for one reading of channel ch, exactly BEHAVIOUR.md section 2 (f[0] at or below the first
   knot, f[15] at or above the last, floor of the linear interpolation between). */
uint16_t gs_calib_force_fast(struct gs_calib *c, uint8_t ch, uint16_t adc);
/* All eight channels at once; returns the summed force S. */
uint32_t gs_calib_convert(struct gs_calib *c, const uint16_t adc[GS_FSR_CHANNELS], uint16_t force_mn[GS_FSR_CHANNELS]);

#endif
