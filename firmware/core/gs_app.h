/* The firmware application: state shared by the dispatcher, the sampler and the grip state machine. */
#ifndef GS_APP_H
#define GS_APP_H

#include <stdint.h>

#include "gs_calib.h"
#include "gs_config.h"
#include "gs_frame.h"
#include "gs_grip.h"
#include "gs_store.h"

#define GS_FIRMWARE_MAJOR 0
#define GS_FIRMWARE_MINOR 1
#define GS_FIRMWARE_PATCH 0

struct gs_app {
    struct gs_config cfg;
    struct gs_calib cal;
    struct gs_rx rx;
    struct gs_grip grip;
    struct gs_store_writer store;
    uint8_t board;             /* GS_BOARD_* */
    uint32_t build_options;    /* GS_BUILD_OPTION_* */
    uint8_t unlocked;          /* a matching schema hash has arrived */
    uint8_t saving;            /* config_save in progress; its reply is sent when done */
    uint8_t save_seq;
    int16_t cache_seq;         /* seq of the last request, -1 before the first */
    uint8_t cache_len;
    uint8_t cache[GS_MAX_ENCODED + 1];
    uint8_t tx_seq;            /* the firmware's own seq for unsolicited frames */
    uint16_t event_index;
    uint32_t dropped;
    uint32_t retransmitted;
    uint32_t now_ms;           /* firmware clock: samples / (GS_SAMPLE_RATE_HZ / 1000) */
    uint32_t host_seen_ms;     /* when the last valid frame from the host arrived */
    uint8_t host_lost;         /* host_lost reported for the current silence */
    uint16_t telemetry_left;   /* samples until the next telemetry frame */
    uint16_t pressure_adc;
    int32_t pressure_pa;
    uint8_t sealed;
};

extern struct gs_app gs_app;

/* After reset: load EEPROM, report boot. The servo is not commanded until the host asks. */
void gs_app_init(uint8_t reset_cause, uint8_t board, uint32_t build_options);
/* One received UART byte. */
void gs_app_rx_byte(uint8_t byte);
/* One sample period: the eight FSR ADC counts and the pressure ADC count. */
void gs_app_sample(const uint16_t fsr_adc[GS_FSR_CHANNELS], uint16_t pressure_adc);
/* Background work between samples (EEPROM writes). */
void gs_app_poll(void);

/* Send an unsolicited event. */
void gs_app_event(uint8_t kind, uint8_t detail, int32_t value);
/* Send any frame; replies take precedence, so unsolicited frames leave room for one reply. */
uint8_t gs_app_send(uint8_t id, uint8_t seq, uint8_t flags, const union gs_message *m);

/* Servo angle (cdeg) <-> pulse (us) of the MG995 linkage: 0 cdeg = 600 us, 18000 cdeg = 2400 us. */
uint16_t gs_servo_pulse_us(int32_t angle_cdeg);
int32_t gs_servo_angle_cdeg(uint16_t pulse_us);

/* Vacuum gauge pressure (Pa) from the XGZP6847A ADC count. */
int32_t gs_pressure_pa(uint16_t adc);

#endif
