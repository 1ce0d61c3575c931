/* The grip state machine and slip detector (firmware/BEHAVIOUR.md), in the firmware's fixed point. */
#ifndef GS_GRIP_H
#define GS_GRIP_H

#include <stdint.h>

#include "gs_config.h"
#include "gs_detector.h"

struct gs_grip {
    uint8_t state;             /* GS_GRIP_STATE_* */
    uint8_t servo_valid;       /* 0 after reset: the servo is not driven until commanded */
    int32_t angle_cdeg;        /* commanded angle, Q0 */
    int32_t angle_acc;         /* closing: fractional centidegrees accumulated, in cdeg * GS_SAMPLE_RATE_HZ */
    uint8_t compensations;
    uint8_t ignore_left;       /* determinants still to ignore after lift */
    uint32_t holdoff_until_ms;
    uint8_t limit_reported;
    struct gs_detector det;
    int16_t last_r_q15;
    uint32_t last_det_micro;
};

void gs_grip_init(struct gs_grip *g);
/* Host commands: return GS_STATUS_OK or GS_STATUS_BAD_STATE. */
uint8_t gs_grip_close(struct gs_grip *g, const struct gs_config *c);
uint8_t gs_grip_lift(struct gs_grip *g, const struct gs_config *c);
uint8_t gs_grip_open(struct gs_grip *g, const struct gs_config *c);
uint8_t gs_grip_hold(struct gs_grip *g, const struct gs_config *c);
/* servo_raw: only in open; the pulse is clamped to the angle limits. */
uint8_t gs_grip_servo_raw(struct gs_grip *g, const struct gs_config *c, uint16_t pulse_us);
/* One sample of calibrated forces at time now_ms; emits events through gs_app_event. */
void gs_grip_sample(struct gs_grip *g, const struct gs_config *c, const uint16_t force_mn[8], uint32_t now_ms);

#endif
