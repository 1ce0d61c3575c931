/* The grip state machine: open, closing, holding, compensating, opening, fault; every limit enforced here. */
#include "gs_grip.h"

#include <string.h>

#include "gs_app.h"

/* Every commanded angle passes through here: [0, max_servo_angle_cdeg] in every state and direction. */
static int32_t capped(const struct gs_config *c, int32_t a)
{
    int32_t max = GS_CFG(c, MAX_SERVO_ANGLE_CDEG);
    return a < 0 ? 0 : (a > max ? max : a);
}

/* The angle the jaws open to: open_angle_cdeg, which a whole-valid config keeps below the cap. */
static int32_t open_angle(const struct gs_config *c)
{
    return capped(c, GS_CFG(c, OPEN_ANGLE_CDEG));
}

void gs_grip_init(struct gs_grip *g)
{
    memset(g, 0, sizeof *g);
    g->state = GS_GRIP_STATE_OPEN;
}

uint8_t gs_grip_close(struct gs_grip *g, const struct gs_config *c, uint8_t *detail)
{
    if (g->state != GS_GRIP_STATE_OPEN) {
        *detail = g->state;
        return GS_STATUS_BAD_STATE;
    }
    if (!g->angle_valid) {
        g->angle = open_angle(c);
        g->angle_valid = 1;
    }
    g->acc = g->angle * 1000;
    g->compensations = 0;
    g->lift_ignore = 0;
    g->holdoff_until = 0;
    g->ramp = 0;
    gs_detector_clear(&g->det);
    g->state = GS_GRIP_STATE_CLOSING;
    return GS_STATUS_OK;
}

uint8_t gs_grip_lift(struct gs_grip *g, const struct gs_config *c, uint8_t *detail)
{
    if (g->state != GS_GRIP_STATE_HOLDING && g->state != GS_GRIP_STATE_COMPENSATING) {
        *detail = g->state;
        return GS_STATUS_BAD_STATE;
    }
    /* blind for as many r values as the paper's ignore_after_lift non-overlapping windows held */
    g->lift_ignore = (uint16_t)(GS_CFG(c, IGNORE_AFTER_LIFT) * g->det.window);
    gs_app_event(GS_EVENT_KIND_LIFTED, 0, GS_CFG(c, IGNORE_AFTER_LIFT));
    return GS_STATUS_OK;
}

uint8_t gs_grip_open(struct gs_grip *g, const struct gs_config *c)
{
    if (!g->angle_valid) {
        g->angle = open_angle(c);
        g->angle_valid = 1;
    }
    gs_app_event(GS_EVENT_KIND_RELEASED, 0, g->angle);
    g->ramp = 0;
    gs_detector_clear(&g->det);
    g->state = GS_GRIP_STATE_OPENING;
    return GS_STATUS_OK;
}

uint8_t gs_grip_hold(struct gs_grip *g)
{
    if (g->state == GS_GRIP_STATE_CLOSING || g->state == GS_GRIP_STATE_OPENING) {
        g->state = GS_GRIP_STATE_OPEN;
    } else if (g->state == GS_GRIP_STATE_COMPENSATING) {
        g->ramp = 0;
        g->state = GS_GRIP_STATE_HOLDING; /* the hold-off keeps running */
    }
    return GS_STATUS_OK;
}

uint8_t gs_grip_servo_raw(struct gs_grip *g, const struct gs_config *c, uint16_t pulse_us, uint8_t *detail)
{
    if (g->state != GS_GRIP_STATE_OPEN) {
        *detail = g->state;
        return GS_STATUS_BAD_STATE;
    }
    if (pulse_us < 500 || pulse_us > 2500) {
        *detail = 0;
        return GS_STATUS_BAD_VALUE;
    }
    g->angle = capped(c, ((int32_t)pulse_us - 500) * 9);
    g->angle_valid = 1;
    return GS_STATUS_OK;
}

static void start_holding(struct gs_grip *g, const struct gs_config *c, const uint16_t f[8])
{
    g->state = GS_GRIP_STATE_HOLDING;
    gs_detector_capture(&g->det, f, (uint8_t)GS_CFG(c, CORRELATION_WINDOW));
}

static void closing(struct gs_grip *g, const struct gs_config *c, const uint16_t f[8], uint32_t total)
{
    uint8_t best = 0;
    for (uint8_t i = 1; i < 8; i++)
        if (f[i] > f[best])
            best = i; /* strictly greater: the lowest index wins ties */
    if ((int32_t)f[best] >= GS_CFG(c, CONTACT_THRESHOLD_MN)) {
        gs_app_event(GS_EVENT_KIND_CONTACT, best, f[best]);
        start_holding(g, c, f);
        return;
    }
    if (total >= (uint32_t)GS_CFG(c, MAX_GRIP_FORCE_MN)) {
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_GRIP_FORCE, (int32_t)total);
        start_holding(g, c, f);
        return;
    }
    g->acc += GS_CFG(c, CLOSING_SPEED_CDEG_PER_S);
    int32_t angle = g->acc / 1000;
    if (angle >= GS_CFG(c, MAX_SERVO_ANGLE_CDEG)) {
        g->angle = GS_CFG(c, MAX_SERVO_ANGLE_CDEG);
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_NO_CONTACT, g->angle);
        g->state = GS_GRIP_STATE_OPEN;
    } else {
        g->angle = angle;
    }
}

static void slip(struct gs_grip *g, const struct gs_config *c, uint32_t t, uint32_t d, uint32_t total)
{
    gs_app_event(GS_EVENT_KIND_SLIP_DETECTED, 0, (int32_t)(d > 0x7FFFFFFFUL ? 0x7FFFFFFFUL : d));
    /* Set by every slip decision, so that a limit cannot produce a flood of events. */
    g->holdoff_until = t + (uint32_t)GS_CFG(c, HOLDOFF_AFTER_COMPENSATION_MS);
    if (g->compensations >= GS_CFG(c, MAX_COMPENSATIONS)) {
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_COMPENSATIONS, g->compensations);
        return;
    }
    if (total >= (uint32_t)GS_CFG(c, MAX_GRIP_FORCE_MN)) {
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_GRIP_FORCE, (int32_t)total);
        return;
    }
    if (g->angle >= GS_CFG(c, MAX_SERVO_ANGLE_CDEG)) {
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_SERVO_ANGLE, g->angle);
        return;
    }
    g->ramp_start = g->angle;
    int32_t target = g->angle + GS_CFG(c, COMPENSATION_STEP_CDEG);
    g->target = target < GS_CFG(c, MAX_SERVO_ANGLE_CDEG) ? target : GS_CFG(c, MAX_SERVO_ANGLE_CDEG);
    g->compensations++;
    gs_app_event(GS_EVENT_KIND_COMPENSATION_APPLIED, g->compensations, g->target);
    g->ramp = 1;
    g->state = GS_GRIP_STATE_COMPENSATING;
}

static void holding(struct gs_grip *g, const struct gs_config *c, const uint16_t f[8], uint32_t total, uint32_t t)
{
    if (!g->det.has_ref) {
        gs_detector_capture(&g->det, f, (uint8_t)GS_CFG(c, CORRELATION_WINDOW)); /* X had zero variance */
    } else {
        uint8_t produced = gs_detector_update(&g->det, f);
        uint8_t ignored = g->lift_ignore > 0;   /* counts r values, whether a window ends or not */
        if (ignored)
            g->lift_ignore--;
        if (produced) {
            g->det_produced = 1;
            if (g->state == GS_GRIP_STATE_COMPENSATING || t < g->holdoff_until)
                ignored = 1;
            if (!ignored && gs_detector_above(&g->det, (uint32_t)GS_CFG(c, SLIP_THRESHOLD_MICRO)))
                slip(g, c, t, gs_detector_value(&g->det), total);
        }
    }
    if (g->state == GS_GRIP_STATE_COMPENSATING) {
        if (g->ramp) {
            if (total >= (uint32_t)GS_CFG(c, MAX_GRIP_FORCE_MN)) {
                /* Stop part-way and take back what the servo has not executed yet (the paper cup). */
                g->ramp = 0;
                int32_t back = g->angle - GS_FORCE_LIMIT_BACKOFF_CDEG;
                g->angle = capped(c, back > g->ramp_start ? back : g->ramp_start);
                gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_GRIP_FORCE, (int32_t)total);
            } else {
                /* The target was capped when the step began; the cap may have been lowered since. */
                int32_t target = capped(c, g->target);
                int32_t a = g->angle + GS_COMPENSATION_RAMP_CDEG;
                g->angle = a < target ? a : target;
                g->ramp = g->angle != target;
            }
        }
        if (!g->ramp && t + 1 >= g->holdoff_until)
            g->state = GS_GRIP_STATE_HOLDING;
    }
}

static void opening(struct gs_grip *g, const struct gs_config *c, uint32_t total)
{
    int32_t target = open_angle(c);
    if (g->angle == target) {
        g->state = GS_GRIP_STATE_OPEN;
    } else if (g->angle > target) {
        int32_t a = g->angle - GS_OPENING_RAMP_CDEG;
        g->angle = a > target ? a : target;
    } else if (total >= (uint32_t)GS_CFG(c, MAX_GRIP_FORCE_MN)) {
        /* An open angle beyond the held angle closes the jaws: the force limit stops it as in closing. */
        gs_app_event(GS_EVENT_KIND_LIMIT_REACHED, GS_LIMIT_MAX_GRIP_FORCE, (int32_t)total);
        g->state = GS_GRIP_STATE_OPEN;
    } else {
        int32_t a = g->angle + GS_OPENING_RAMP_CDEG;
        g->angle = a < target ? a : target;
    }
}

void gs_grip_sample(struct gs_grip *g, const struct gs_config *c, const uint16_t adc[8],
                    const uint16_t force_mn[8], uint32_t total_mn, uint32_t t)
{
    g->det_produced = 0;
    /* A lowered max_servo_angle_cdeg takes effect at once, whatever the state (never beyond the cap). */
    if (g->angle_valid)
        g->angle = capped(c, g->angle);
    /* Only while gripping: in OPEN and OPENING a shorted sensor must never stop a release. */
    if (g->state == GS_GRIP_STATE_CLOSING || g->state == GS_GRIP_STATE_HOLDING ||
        g->state == GS_GRIP_STATE_COMPENSATING) {
        for (uint8_t ch = 0; ch < 8; ch++) {
            if (adc[ch] >= GS_ADC_FULL_SCALE) {
                /* Keep the angle: releasing could drop the object. */
                gs_app_event(GS_EVENT_KIND_FAULT, GS_FAULT_CODE_SENSOR_SATURATED, ch);
                g->ramp = 0;
                g->state = GS_GRIP_STATE_FAULT;
                break;
            }
        }
    }
    switch (g->state) {
    case GS_GRIP_STATE_CLOSING:
        closing(g, c, force_mn, total_mn);
        break;
    case GS_GRIP_STATE_HOLDING:
    case GS_GRIP_STATE_COMPENSATING:
        holding(g, c, force_mn, total_mn, t);
        break;
    case GS_GRIP_STATE_OPENING:
        opening(g, c, total_mn);
        break;
    default:
        break;
    }
}
