/* The application loop body: calibrate, run the grip state machine, telemetry, vacuum and host liveness. */
#include "gs_app.h"

#include <string.h>

#include "gs_hal.h"

struct gs_app gs_app;

/* Room kept free in the transmit buffer for one reply: replies take precedence over telemetry. */
#define REPLY_RESERVE (GS_MAX_ENCODED + 1)

uint8_t gs_app_send(uint8_t id, uint8_t seq, uint8_t flags, const union gs_message *m)
{
    uint8_t payload[GS_MAX_PAYLOAD];
    uint8_t frame[GS_MAX_ENCODED + 1];
    uint8_t len = gs_encode_payload(id, m, payload);
    uint8_t n = gs_frame_encode(id, seq, flags, payload, len, frame);
    /* Unsolicited frames must not crowd out a reply: they leave room for the longest one. */
    uint16_t need = (uint16_t)(n + ((flags & GS_FRAME_FLAG_REPLY) ? 0 : REPLY_RESERVE));
    if (n && gs_hal_tx_free() >= need && gs_hal_tx(frame, n))
        return 1;
    gs_app.dropped++;
    return 0;
}

/* Events and telemetry raised while a sample is processed wait here; gs_app_flush() encodes them
   after the sample's pass. Encoding a frame (payload, CRC, COBS) costs 100-200 us on the AVR, and a
   slip pass with its events and telemetry came to 1.1-1.3 ms, longer than a sample period
   (BEHAVIOUR.md section 9). Whatever is raised while frames wait queues behind them: the order on
   the wire is the order they were raised in. */
#define PENDING_MAX 6
struct pending {
    uint8_t id, seq;
    union {
        struct gs_event event;
        struct gs_telemetry telemetry;
    } m;
};
static struct pending pending[PENDING_MAX];
static uint8_t pending_head, pending_len, in_sample;

static void unsolicited(uint8_t id, const union gs_message *m)
{
    /* The seq advances even when the frame is dropped, so the host sees the gap. */
    uint8_t seq = gs_app.tx_seq++;
    if (!in_sample && !pending_len) {
        gs_app_send(id, seq, 0, m);
        return;
    }
    if (pending_len == PENDING_MAX) {
        gs_app.dropped++;
        return;
    }
    struct pending *p = &pending[(pending_head + pending_len++) % PENDING_MAX];
    p->id = id;
    p->seq = seq;
    if (id == GS_MSG_TELEMETRY)
        p->m.telemetry = m->telemetry;
    else
        p->m.event = m->event;
}

uint8_t gs_app_pending(void)
{
    return pending_len != 0;
}

uint8_t gs_app_flush(void)
{
    if (!pending_len)
        return 0;
    const struct pending *p = &pending[pending_head];
    union gs_message m;
    if (p->id == GS_MSG_TELEMETRY)
        m.telemetry = p->m.telemetry;
    else
        m.event = p->m.event;
    pending_head = (uint8_t)((pending_head + 1) % PENDING_MAX);
    pending_len--;
    gs_app_send(p->id, p->seq, 0, &m);
    return 1;
}

void gs_app_event(uint8_t kind, uint8_t detail, int32_t value)
{
    union gs_message m;
    m.event.time_ms = gs_app.now_ms;
    m.event.event_index = gs_app.event_index++;
    m.event.kind = kind;
    m.event.detail = detail;
    m.event.value = value;
    unsolicited(GS_MSG_EVENT, &m);
}

uint16_t gs_servo_pulse_us(int32_t angle_cdeg)
{
    /* 9 cdeg per us, 500 us = 0 deg, rounded: (angle + 4) / 9 (BEHAVIOUR.md section 6). */
    return (uint16_t)(500 + (angle_cdeg + 4) / 9);
}

int32_t gs_pressure_pa(uint16_t adc, int16_t *mv_out)
{
    /* XGZP6847A vacuum range: 0.5 V = -100 kPa, 4.5 V = 0 kPa on the 5 V reference, 25 Pa per mV. */
    int32_t mv = ((int32_t)adc * 5000) >> 10;
    *mv_out = (int16_t)mv;
    return (mv - 500) * 25 - 100000;
}

void gs_app_init(uint8_t reset_cause, uint8_t board, uint32_t build_options)
{
    memset(&gs_app, 0, sizeof gs_app);
    pending_head = pending_len = in_sample = 0;
    gs_app.board = board;
    gs_app.build_options = build_options;
    gs_rx_init(&gs_app.rx);
    gs_grip_init(&gs_app.grip);
    /* A lone delimiter first ends whatever partial frame a reset cut off on the line. */
    static const uint8_t delimiter = 0;
    gs_hal_tx(&delimiter, 1);
    gs_app.reset_cause = reset_cause;
    uint8_t source = gs_store_load(&gs_app.cfg, &gs_app.cal, &gs_app.store);
    for (uint8_t ch = 0; ch < GS_FSR_CHANNELS; ch++)
        gs_calib_prepare(&gs_app.cal, ch);
    gs_app_event(GS_EVENT_KIND_BOOT, reset_cause, 0);
    /* Only when no copy survived: an older copy still holds the user's settings (board_status tells). */
    if (source == GS_CONFIG_SOURCE_DEFAULTS_CORRUPT)
        gs_app_event(GS_EVENT_KIND_FAULT, GS_FAULT_CODE_EEPROM_CORRUPT, 0);
}

void gs_app_resume_pulse(uint16_t pulse_us)
{
    /* As servo_raw computes it, so the first sample's pulse is the very width kept: the servo does not
       move, unless the (reloaded) max_servo_angle_cdeg is lower. */
    int32_t angle = ((int32_t)pulse_us - 500) * 9;
    int32_t cap = GS_CFG(&gs_app.cfg, MAX_SERVO_ANGLE_CDEG);
    gs_app.grip.angle = angle < 0 ? 0 : angle > cap ? cap : angle;
    gs_app.grip.angle_valid = 1;
}

/* The width for the latest commanded angle to the board; the first change of a compensation starts a new
   servo frame at once (the slip-to-pulse latency would otherwise carry up to one 20 ms frame). */
static void servo_update(void)
{
    uint8_t compensating = gs_app.grip.state == GS_GRIP_STATE_COMPENSATING;
    if (!compensating)
        gs_app.servo_urgent_done = 0;
    /* The pulse is recomputed only when the angle changed: (angle + 4) / 9 is a 32-bit division. */
    if (!gs_app.grip.angle_valid || (gs_app.servo_pulse_us && gs_app.grip.angle == gs_app.servo_angle))
        return;
    gs_app.servo_angle = gs_app.grip.angle;
    uint16_t pulse = gs_servo_pulse_us(gs_app.grip.angle);
    if (pulse == gs_app.servo_pulse_us)
        return;
    gs_app.servo_pulse_us = pulse;
    if (compensating && !gs_app.servo_urgent_done) {
        gs_app.servo_urgent_done = 1;
        gs_hal_servo_pulse_now(pulse);
    } else {
        gs_hal_servo_pulse_us(pulse);
    }
}

static void telemetry(uint32_t t, const uint16_t force_mn[GS_FSR_CHANNELS])
{
    union gs_message m;
    m.telemetry.time_ms = t;
    memcpy(m.telemetry.force_mn, force_mn, sizeof m.telemetry.force_mn);
    m.telemetry.correlation_q15 = gs_app.grip.det.r_q15;
    m.telemetry.slip_determinant_micro = gs_detector_value(&gs_app.grip.det);
    m.telemetry.state = gs_app.grip.state;
    m.telemetry.servo_angle_cdeg = gs_app.grip.angle_valid ? (int16_t)gs_app.grip.angle : -1;
    m.telemetry.vacuum_pressure_pa = gs_app.pressure_pa;
    unsolicited(GS_MSG_TELEMETRY, &m);
}

static void vacuum(uint16_t adc)
{
    int16_t mv;
    if (!(gs_app.build_options & GS_BUILD_OPTION_PRESSURE_SENSOR))
        return;
    gs_app.pressure_pa = gs_pressure_pa(adc, &mv);
    if (mv < 400 || mv > 4600) {
        /* Out of the sensor's 0.5-4.5 V: unplugged or broken; no seal decisions on such a value. */
        if (!gs_app.pressure_fault) {
            gs_app.pressure_fault = 1;
            gs_app_event(GS_EVENT_KIND_FAULT, GS_FAULT_CODE_PRESSURE_SENSOR, mv);
        }
        return;
    }
    gs_app.pressure_fault = 0;
    int32_t seal = GS_CFG(&gs_app.cfg, VACUUM_SEAL_THRESHOLD_PA);
    int32_t hyst = GS_CFG(&gs_app.cfg, VACUUM_HYSTERESIS_PA);
    if (!gs_app.sealed && gs_app.pressure_pa <= seal) {
        gs_app.sealed = 1;
        gs_app_event(GS_EVENT_KIND_VACUUM_SEALED, 0, gs_app.pressure_pa);
    } else if (gs_app.sealed && gs_app.pressure_pa > seal + hyst) {
        gs_app.sealed = 0;
        gs_app_event(GS_EVENT_KIND_VACUUM_LEAK, 0, gs_app.pressure_pa);
    }
}

static void host_watchdog(uint32_t t)
{
    uint8_t s = gs_app.grip.state;
    if (s != GS_GRIP_STATE_HOLDING && s != GS_GRIP_STATE_COMPENSATING)
        return;
    if (!gs_app.host_lost && t - gs_app.host_seen_ms >= (uint32_t)GS_CFG(&gs_app.cfg, HOST_TIMEOUT_MS)) {
        /* Keep holding: dropping the object is worse than holding it too long. */
        gs_app.host_lost = 1;
        gs_app_event(GS_EVENT_KIND_HOST_LOST, 0, (int32_t)(t - gs_app.host_seen_ms));
    }
}

void gs_app_sample(const uint16_t adc[GS_FSR_CHANNELS + 1])
{
    /* BEHAVIOUR.md section 9: convert, state machine, vacuum, host watchdog, telemetry, servo; t += 1. */
    uint16_t force[GS_FSR_CHANNELS];
    uint32_t t = gs_app.now_ms;
    in_sample = 1;
    uint32_t total = gs_calib_convert(&gs_app.cal, adc, force);
    gs_grip_sample(&gs_app.grip, &gs_app.cfg, adc, force, total, t);
    vacuum(adc[GS_FSR_CHANNELS]);
    host_watchdog(t);
    /* Telemetry when t % (1000 / rate) == 0, with the phase kept incrementally: two 32-bit divisions
       per sample would cost about 80 us on the AVR. */
    int32_t rate = GS_CFG(&gs_app.cfg, TELEMETRY_RATE_HZ);
    if (rate != gs_app.tm_rate) {
        gs_app.tm_rate = rate;
        if (rate > 0) {
            gs_app.tm_period = (uint16_t)(GS_SAMPLE_RATE_HZ / rate);
            gs_app.tm_phase = (uint16_t)(t % gs_app.tm_period);
        }
    }
    if (rate > 0) {
        if (gs_app.tm_phase == 0)
            telemetry(t, force);
        if (++gs_app.tm_phase == gs_app.tm_period)
            gs_app.tm_phase = 0;
    }
    servo_update();
    gs_app.now_ms = t + 1;
    in_sample = 0;
}
