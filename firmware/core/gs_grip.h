/* The grip state machine (firmware/BEHAVIOUR.md sections 4-7), mirroring host/gripsense/slip/grip.py. */
#ifndef GS_GRIP_H
#define GS_GRIP_H

#include <stdint.h>

#include "gs_config.h"
#include "gs_detector.h"

/* 10 cdeg per sample (100 deg/s): a 5 deg step spans 2.5 servo frames, so the force limit can act. */
#define GS_COMPENSATION_RAMP_CDEG 10
/* The servo takes a new pulse every 20 ms, so the force seen now is that of the angle one frame ago:
   on the force limit the ramp steps back by one frame's worth of ramp (BEHAVIOUR.md section 5). */
#define GS_FORCE_LIMIT_BACKOFF_CDEG (20 * GS_COMPENSATION_RAMP_CDEG)
#define GS_OPENING_RAMP_CDEG 30       /* per sample while opening */
#define GS_ADC_FULL_SCALE 1023

struct gs_grip {
    uint8_t state;            /* GS_GRIP_STATE_* */
    uint8_t angle_valid;      /* 0 after reset: the servo is not driven until a command moves it */
    uint8_t ramp;             /* compensation ramp running */
    uint8_t compensations;
    uint16_t lift_ignore;     /* r values still blind after grip_lift (ignore_after_lift x N) */
    int32_t angle;            /* commanded angle, cdeg */
    int32_t acc;              /* closing: the angle in 1/1000 cdeg */
    int32_t target;           /* compensation ramp target, cdeg */
    int32_t ramp_start;       /* the angle when the compensation step began */
    uint32_t holdoff_until;   /* sample index */
    struct gs_detector det;
    uint8_t det_produced;     /* this sample produced a determinant (gs_detector_value) */
};

void gs_grip_init(struct gs_grip *g);
/* Host commands: GS_STATUS_* (with *detail for naks). */
uint8_t gs_grip_close(struct gs_grip *g, const struct gs_config *c, uint8_t *detail);
uint8_t gs_grip_lift(struct gs_grip *g, const struct gs_config *c, uint8_t *detail);
uint8_t gs_grip_open(struct gs_grip *g, const struct gs_config *c);
uint8_t gs_grip_hold(struct gs_grip *g);
uint8_t gs_grip_servo_raw(struct gs_grip *g, const struct gs_config *c, uint16_t pulse_us, uint8_t *detail);
/* Sample t: saturation check and the state machine step; events go out through gs_app_event. */
void gs_grip_sample(struct gs_grip *g, const struct gs_config *c, const uint16_t adc[8],
                    const uint16_t force_mn[8], uint32_t total_mn, uint32_t t);

#endif
