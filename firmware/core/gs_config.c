/* Configuration values with the limits from protocol/gripsense.toml (via gs_config_limits). */
#include "gs_config.h"

void gs_config_defaults(struct gs_config *c)
{
    for (uint8_t id = 1; id <= GS_CONFIG_COUNT; id++) {
        int32_t lo, hi, def;
        gs_config_limits(id, &lo, &hi, &def);
        c->value[id - 1] = def;
    }
}

static uint8_t acceptable(uint8_t id, int32_t v)
{
    int32_t lo, hi, def;
    if (!gs_config_limits(id, &lo, &hi, &def))
        return 0;
    if (v < lo || v > hi)
        return 0;
    /* Telemetry is sent every (sample rate / telemetry rate) samples: only exact divisors keep it periodic. */
    if (id == GS_CONFIG_PARAM_TELEMETRY_RATE_HZ && v != 0 && GS_SAMPLE_RATE_HZ % v != 0)
        return 0;
    return 1;
}

uint8_t gs_config_set(struct gs_config *c, uint8_t id, int32_t v)
{
    int32_t lo, hi, def;
    if (id == 0 || id > GS_CONFIG_COUNT || !gs_config_limits(id, &lo, &hi, &def))
        return GS_STATUS_UNKNOWN_PARAM;
    if (!acceptable(id, v))
        return GS_STATUS_BAD_VALUE;
    c->value[id - 1] = v;
    return GS_STATUS_OK;
}

uint8_t gs_config_get(const struct gs_config *c, uint8_t id, int32_t *v)
{
    if (id == 0 || id > GS_CONFIG_COUNT)
        return GS_STATUS_UNKNOWN_PARAM;
    *v = c->value[id - 1];
    return GS_STATUS_OK;
}

uint8_t gs_config_valid(const struct gs_config *c)
{
    for (uint8_t id = 1; id <= GS_CONFIG_COUNT; id++)
        if (!acceptable(id, c->value[id - 1]))
            return 0;
    return 1;
}
