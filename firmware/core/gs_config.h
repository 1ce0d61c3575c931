/* Run-time configuration: one int32 per parameter, range-checked against the generated limits. */
#ifndef GS_CONFIG_H
#define GS_CONFIG_H

#include <stdint.h>

#include "gs_protocol.h"

struct gs_config {
    int32_t value[GS_CONFIG_COUNT]; /* index = parameter id - 1 */
};

/* The sample rate the board samples all channels at; the detector's time base. */
#define GS_SAMPLE_RATE_HZ 1000

void gs_config_defaults(struct gs_config *c);
/* GS_STATUS_OK, GS_STATUS_UNKNOWN_PARAM or GS_STATUS_BAD_VALUE (the old value stays). */
uint8_t gs_config_set(struct gs_config *c, uint8_t id, int32_t v);
uint8_t gs_config_get(const struct gs_config *c, uint8_t id, int32_t *v);
/* 1 when every value is within its limits (used on values loaded from EEPROM). */
uint8_t gs_config_valid(const struct gs_config *c);

#define GS_CFG(c, NAME) ((c)->value[GS_CONFIG_PARAM_##NAME - 1])

#endif
