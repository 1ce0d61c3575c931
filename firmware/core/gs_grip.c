/* The grip state machine (firmware/BEHAVIOUR.md): open, closing, holding, compensating, with hard limits. */
#include "gs_grip.h"

#include <string.h>

#include "gs_app.h"
#include "gs_hal.h"

static void command(struct gs_grip *g, int32_t angle_cdeg)
{
    g->angle_cdeg = angle_cdeg;
    g->servo_valid = 1;
    gs_hal_servo_pulse_us(gs_servo_pulse_us(angle_cdeg));
}

void gs_grip_init(struct gs_grip *g)
{
    memset(g, 0, sizeof *g);
    g->state = GS_GRIP_STATE_OPEN;
}

uint8_t gs_grip_close(struct gs_grip *g, const struct gs_config *c)
{
    if (g->state != GS_GRIP_STATE_OPEN)
        return GS_STATUS_BAD_STATE;
    if (!g->servo_valid)
        command(g, GS_CFG(c, OPEN_ANGLE_CDEG));
    g->state = GS_GRIP_STATE_CLOSING;
    return GS_STATUS_OK;
}

uint8_t gs_grip_lift(struct gs_grip *g, const struct gs_config *c)
{
    if (g->state != GS_GRIP_STATE_HOLDING && g->state != GS_GRIP_STATE_COMPENSATING)
        return GS_STATUS_BAD_STATE;
    g->ignore_left = (uint8_t)GS_CFG(c, IGNORE_AFTER_LIFT);
    gs_app_event(GS_EVENT_KIND_LIFTED, 0, 0);
    return GS_STATUS_OK;
}

uint8_t gs_grip_open(struct gs_grip *g, const struct gs_config *c)
{
    command(g, GS_CFG(c, OPEN_ANGLE_CDEG));
    g->state = GS_GRIP_STATE_OPEN;
    gs_app_event(GS_EVENT_KIND_RELEASED, 0, g->angle_cdeg);
    return GS_STATUS_OK;
}

uint8_t gs_grip_hold(struct gs_grip *g, const struct gs_config *c)
{
    (void)c;
    if (g->state == GS_GRIP_STATE_CLOSING || g->state == GS_GRIP_STATE_COMPENSATING)
        g->state = GS_GRIP_STATE_HOLDING;
    return GS_STATUS_OK;
}

uint8_t gs_grip_servo_raw(struct gs_grip *g, const struct gs_config *c, uint16_t pulse_us)
{
    if (g->state != GS_GRIP_STATE_OPEN)
        return GS_STATUS_BAD_STATE;
    int32_t a = gs_servo_angle_cdeg(pulse_us);
    if (a > GS_CFG(c, MAX_SERVO_ANGLE_CDEG))
        a = GS_CFG(c, MAX_SERVO_ANGLE_CDEG);
    g->angle_cdeg = a;
    g->servo_valid = 1;
    gs_hal_servo_pulse_us(gs_servo_pulse_us(a));
    return GS_STATUS_OK;
}

void gs_grip_sample(struct gs_grip *g, const struct gs_config *c, const uint16_t force_mn[8], uint32_t now_ms)
{
    (void)g;
    (void)c;
    (void)force_mn;
    (void)now_ms;
}
