/* Piecewise-linear ADC -> mN; the integer rounding here is the reference's (firmware/BEHAVIOUR.md). */
#include "gs_calib.h"

#include <string.h>

#include "gs_fixed.h"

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
        gs_calib_prepare(c, ch);
    }
}

void gs_calib_prepare(struct gs_calib *c, uint8_t ch)
{
    const struct gs_calib_table *t = &c->ch[ch];
    struct gs_calib_fast *f = &c->fast[ch];
    for (uint8_t i = 0; i + 1 < GS_CALIBRATION_KNOTS; i++) {
        uint16_t df = (uint16_t)(t->force_mn[i + 1] - t->force_mn[i]);
        uint16_t span = (uint16_t)(t->adc[i + 1] - t->adc[i]);
        f->whole[i] = df / span;
        f->frac[i] = gs_udiv_q16((uint32_t)(df % span) << 16, span); /* part < span: quotient < 2^16 */
    }
    f->seg = 0;
    for (uint8_t j = 0; j < 16; j++)
        f->tag[j] = 0xFFFF;
}

static inline uint16_t convert(const struct gs_calib_table *t, struct gs_calib_fast *fast, uint16_t adc)
{
    const uint16_t *k = t->adc, *f = t->force_mn;
    uint8_t slot = adc & 15;
    if (fast->tag[slot] == adc)
        return fast->val[slot];
    fast->tag[slot] = adc;
    if (adc <= k[0])
        return fast->val[slot] = f[0];
    if (adc >= k[GS_CALIBRATION_KNOTS - 1])
        return fast->val[slot] = f[GS_CALIBRATION_KNOTS - 1];
    uint8_t i = fast->seg;
    if (!(k[i] <= adc && adc < k[i + 1])) {
        i = 0;
        while (k[i + 1] <= adc)
            i++;
        fast->seg = i;
    }
    /* floor(df x / span) = whole x + floor(part x / span), as df x = (whole span + part) x; whole x <= df
       fits 16 bits. With frac = floor(part 2^16 / span), (x frac) >> 16 is the exact quotient or one less
       (x < 2^10 keeps the error below 1): one comparison decides. */
    uint16_t k0 = k[i], f0 = f[i];
    uint16_t x = (uint16_t)(adc - k0);
    uint16_t span = (uint16_t)(k[i + 1] - k0);
    uint16_t whole = fast->whole[i];
    uint16_t part = (uint16_t)((uint16_t)(f[i + 1] - f0) - whole * span);
    uint16_t q = (uint16_t)(((uint32_t)x * fast->frac[i]) >> 16);
    if ((uint32_t)(q + 1) * span <= (uint32_t)part * x)
        q++;
    return fast->val[slot] = (uint16_t)(f0 + whole * x + q);
}

uint16_t gs_calib_force_fast(struct gs_calib *c, uint8_t ch, uint16_t adc)
{
    return convert(&c->ch[ch], &c->fast[ch], adc);
}

uint32_t gs_calib_convert(struct gs_calib *c, const uint16_t adc[GS_FSR_CHANNELS], uint16_t force_mn[GS_FSR_CHANNELS])
{
    uint32_t total = 0;
    const struct gs_calib_table *t = c->ch;
    struct gs_calib_fast *fast = c->fast;
    for (uint8_t ch = 0; ch < GS_FSR_CHANNELS; ch++, t++, fast++) {
        uint16_t f = convert(t, fast, adc[ch]);
        force_mn[ch] = f;
        total += f;
    }
    return total;
}
