/* Piecewise-linear ADC -> mN; the integer rounding here is the reference's (firmware/BEHAVIOUR.md). */
#include "gs_calib.h"

#include <string.h>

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
    if (adc >= t->adc[GS_CALIBRATION_KNOTS - 1])
        return t->force_mn[GS_CALIBRATION_KNOTS - 1];
    uint8_t i = 0;
    while (t->adc[i + 1] <= adc)
        i++;
    /* (f[i+1] - f[i]) * (adc - k[i]) <= 65535 * 1022 < 2^26: fits uint32_t. */
    uint32_t num = (uint32_t)(uint16_t)(t->force_mn[i + 1] - t->force_mn[i]) * (uint16_t)(adc - t->adc[i]);
    return (uint16_t)(t->force_mn[i] + num / (uint16_t)(t->adc[i + 1] - t->adc[i]));
}

/* The default table of every channel (BEHAVIOUR.md section 2): it inverts the emulator's nominal
   sensor chain (FSR 400 against a 4.7 kOhm divider resistor on 5 V), copied, not recomputed. */
static const uint16_t default_adc[GS_CALIBRATION_KNOTS] = {
    0, 60, 107, 160, 220, 290, 370, 450, 530, 610, 690, 760, 830, 890, 940, 980};
static const uint16_t default_force_mn[GS_CALIBRATION_KNOTS] = {
    0, 107, 200, 316, 467, 674, 965, 1337, 1830, 2513, 3524, 4912, 7305, 11353, 19170, 38363};

void gs_calib_defaults(struct gs_calib *c)
{
    for (uint8_t ch = 0; ch < GS_FSR_CHANNELS; ch++) {
        memcpy(c->ch[ch].adc, default_adc, sizeof default_adc);
        memcpy(c->ch[ch].force_mn, default_force_mn, sizeof default_force_mn);
    }
}
