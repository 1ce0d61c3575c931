/* The EEPROM image: magic, version, configuration, calibration, CRC-16; saved without blocking. */
#ifndef GS_STORE_H
#define GS_STORE_H

#include <stdint.h>

#include "gs_calib.h"
#include "gs_config.h"

#define GS_STORE_VERSION 1
#define GS_STORE_MAGIC0 'G'
#define GS_STORE_MAGIC1 'S'
/* magic(2) version(1) config(4 each) calibration(64 each) crc(2) */
#define GS_STORE_SIZE (3 + 4 * GS_CONFIG_COUNT + 4 * GS_CALIBRATION_KNOTS * GS_FSR_CHANNELS + 2)

#define GS_LOAD_OK 0
#define GS_LOAD_BLANK 1    /* never saved: defaults in use */
#define GS_LOAD_CORRUPT 2  /* bad magic, version, CRC or value: defaults in use */

/* Loads into *cfg and *cal, or fills them with defaults; returns GS_LOAD_*. */
uint8_t gs_store_load(struct gs_config *cfg, struct gs_calib *cal);

struct gs_store_writer {
    uint16_t pos;     /* next image byte to write */
    uint16_t crc;
    uint8_t active;
};

/* Starts a save of *cfg and *cal, which must not change until gs_store_poll() reports the end. */
void gs_store_begin(struct gs_store_writer *w, const struct gs_config *cfg, const struct gs_calib *cal);
/* Writes what the EEPROM allows now; returns 0 while busy, 1 when done and verified, 2 when the verify failed. */
uint8_t gs_store_poll(struct gs_store_writer *w, const struct gs_config *cfg, const struct gs_calib *cal);

#endif
