/* Piecewise-linear ADC -> mN; the integer rounding here is the reference's (firmware/BEHAVIOUR.md). */
#include "gs_calib.h"

uint8_t gs_calib_check(const struct gs_calib_table *t)
{
    for (uint8_t i = 0; i < GS_CALIBRATION_KNOTS; i++) {
        if (t->adc[i] > 1023 || (i && t->adc[i] <= t->adc[i - 1]))
            return 2;
    }
    for (uint8_t i = 1; i < GS_CALIBRATION_KNOTS; i++) {
        if (t->force_mn[i] < t->force_mn[i - 1])
            return 3;
    }
    return 0;
}

uint16_t gs_calib_force(const struct gs_calib_table *t, uint16_t adc)
{
    if (adc <= t->adc[0])
        return t->force_mn[0];
    for (uint8_t i = 1; i < GS_CALIBRATION_KNOTS; i++) {
        if (adc <= t->adc[i]) {
            uint16_t a0 = t->adc[i - 1], f0 = t->force_mn[i - 1];
            uint32_t num = (uint32_t)(adc - a0) * (uint16_t)(t->force_mn[i] - f0);
            return (uint16_t)(f0 + num / (uint16_t)(t->adc[i] - a0));
        }
    }
    return t->force_mn[GS_CALIBRATION_KNOTS - 1];
}

/* Until a sensor is calibrated: the FSR 400 divider model F = F_half * adc / (1023 - adc), F_half = 10 N. */
static const uint16_t default_adc[GS_CALIBRATION_KNOTS] = {
    0, 8, 16, 32, 64, 128, 192, 256, 320, 384, 448, 512, 640, 768, 896, 1000};

void gs_calib_defaults(struct gs_calib *c)
{
    for (uint8_t ch = 0; ch < GS_FSR_CHANNELS; ch++) {
        for (uint8_t i = 0; i < GS_CALIBRATION_KNOTS; i++) {
            uint32_t a = default_adc[i];
            uint32_t f = 10000UL * a / (1023UL - a);
            c->ch[ch].adc[i] = (uint16_t)a;
            c->ch[ch].force_mn[i] = (uint16_t)(f > 65535UL ? 65535UL : f);
        }
    }
}
