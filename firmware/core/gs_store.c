/* EEPROM image: bytes are computed from the live structs so no RAM copy is needed; only changed bytes are written. */
#include "gs_store.h"

#include <string.h>

#include "gs_crc.h"
#include "gs_hal.h"

#define CFG_AT 3
#define CAL_AT (CFG_AT + 4 * GS_CONFIG_COUNT)
#define CRC_AT (GS_STORE_SIZE - 2)

/* The byte at `pos` of the image of (cfg, cal), for pos < CRC_AT. */
static uint8_t image_byte(uint16_t pos, const struct gs_config *cfg, const struct gs_calib *cal)
{
    if (pos == 0) return GS_STORE_MAGIC0;
    if (pos == 1) return GS_STORE_MAGIC1;
    if (pos == 2) return GS_STORE_VERSION;
    if (pos < CAL_AT) {
        uint16_t k = (uint16_t)(pos - CFG_AT);
        return (uint8_t)((uint32_t)cfg->value[k / 4] >> (8 * (k % 4)));
    }
    uint16_t k = (uint16_t)(pos - CAL_AT);
    const struct gs_calib_table *t = &cal->ch[k / (4 * GS_CALIBRATION_KNOTS)];
    k %= 4 * GS_CALIBRATION_KNOTS;
    uint16_t v = k < 2 * GS_CALIBRATION_KNOTS ? t->adc[k / 2] : t->force_mn[(k - 2 * GS_CALIBRATION_KNOTS) / 2];
    return (uint8_t)(v >> (8 * (k % 2)));
}

uint8_t gs_store_load(struct gs_config *cfg, struct gs_calib *cal)
{
    uint8_t m0 = gs_hal_eeprom_read(0), m1 = gs_hal_eeprom_read(1), ver = gs_hal_eeprom_read(2);
    gs_config_defaults(cfg);
    gs_calib_defaults(cal);
    if (m0 == 0xFF && m1 == 0xFF && ver == 0xFF)
        return GS_LOAD_BLANK;
    if (m0 != GS_STORE_MAGIC0 || m1 != GS_STORE_MAGIC1 || ver != GS_STORE_VERSION)
        return GS_LOAD_CORRUPT;
    struct gs_config c;
    struct gs_calib_table kch[GS_FSR_CHANNELS];
    uint16_t crc = 0;
    for (uint16_t pos = 0; pos < CRC_AT; pos++) {
        uint8_t b = gs_hal_eeprom_read(pos);
        crc = gs_crc16_update(crc, &b, 1);
        if (pos >= CFG_AT && pos < CAL_AT) {
            uint16_t i = (uint16_t)(pos - CFG_AT);
            if (i % 4 == 0) c.value[i / 4] = 0;
            c.value[i / 4] = (int32_t)((uint32_t)c.value[i / 4] | ((uint32_t)b << (8 * (i % 4))));
        } else if (pos >= CAL_AT) {
            uint16_t i = (uint16_t)(pos - CAL_AT);
            struct gs_calib_table *t = &kch[i / (4 * GS_CALIBRATION_KNOTS)];
            i %= 4 * GS_CALIBRATION_KNOTS;
            uint16_t *v = i < 2 * GS_CALIBRATION_KNOTS ? &t->adc[i / 2] : &t->force_mn[(i - 2 * GS_CALIBRATION_KNOTS) / 2];
            if (i % 2 == 0) *v = b;
            else *v = (uint16_t)(*v | ((uint16_t)b << 8));
        }
    }
    uint16_t stored = (uint16_t)(gs_hal_eeprom_read(CRC_AT) | ((uint16_t)gs_hal_eeprom_read(CRC_AT + 1) << 8));
    if (stored != crc || !gs_config_valid(&c))
        return GS_LOAD_CORRUPT;
    for (uint8_t ch = 0; ch < GS_FSR_CHANNELS; ch++)
        if (gs_calib_check(&kch[ch]))
            return GS_LOAD_CORRUPT;
    memcpy(cfg, &c, sizeof c);
    memcpy(cal->ch, kch, sizeof kch);
    return GS_LOAD_OK;
}

void gs_store_begin(struct gs_store_writer *w, const struct gs_config *cfg, const struct gs_calib *cal)
{
    w->pos = 0;
    w->crc = 0; /* accumulated while the data bytes pass, complete when the CRC bytes are due */
    w->active = 1;
    (void)cfg;
    (void)cal;
}

static uint8_t wanted(const struct gs_store_writer *w, uint16_t pos, const struct gs_config *cfg,
                      const struct gs_calib *cal)
{
    return pos < CRC_AT ? image_byte(pos, cfg, cal) : (uint8_t)(w->crc >> (8 * (pos - CRC_AT)));
}

/* Bytes compared per poll: keeps each main-loop pass short (the sampler must not wait on the EEPROM). */
#define STORE_BUDGET 16

uint8_t gs_store_poll(struct gs_store_writer *w, const struct gs_config *cfg, const struct gs_calib *cal)
{
    if (!w->active)
        return 1;
    for (uint8_t n = 0; n < STORE_BUDGET; n++) {
        if (!gs_hal_eeprom_ready())
            return 0;
        if (w->pos < GS_STORE_SIZE) {
            /* Write phase: only bytes that differ, as each write costs 3.4 ms and wears the cell. */
            uint8_t want = wanted(w, w->pos, cfg, cal);
            uint16_t pos = w->pos++;
            if (pos < CRC_AT)
                w->crc = gs_crc16_update(w->crc, &want, 1);
            if (gs_hal_eeprom_read(pos) != want) {
                gs_hal_eeprom_write(pos, want);
                return 0;
            }
        } else if (w->pos < 2 * GS_STORE_SIZE) {
            /* Verify phase: read everything back. */
            uint16_t pos = (uint16_t)(w->pos - GS_STORE_SIZE);
            w->pos++;
            if (gs_hal_eeprom_read(pos) != wanted(w, pos, cfg, cal)) {
                w->active = 0;
                return 2;
            }
        } else {
            w->active = 0;
            return 1;
        }
    }
    return 0;
}
