/* The portable core as a native program: pytest drives it line by line (tests/firmware, firmware_sim/native.py).

   Commands (hex strings without spaces; every answer ends with a line "."):
     crc HEX                    -> crc XXXX
     cobs_encode HEX            -> cobs HEX STATUS
     cobs_decode HEX            -> cobs HEX STATUS
     codec ID HEX               -> codec ok HEX | codec err N   (generated decode, then encode)
     frame ID SEQ FLAGS HEX     -> frame HEX
     udiv NUM DEN               -> udiv FAST EXACT (gs_udiv_q16 and C's / ; quotient < 2^16)
     above RE IM N T            -> above FAST D (gs_detector_above and gs_detector_value of bin-1 sums RE,
                                   IM over N values, threshold T)
     calib K0..K15 F0..F15 A... -> calib F... : the fast conversion of the readings A, in order (its
                                   segment and last-value caches carry from one reading to the next)
     boot CAUSE                 -> a reset with the EEPROM as it is (the servo pulse kept unless CAUSE is
                                   power-on, as on the board); the boot frames follow
     rx HEX                     -> feed UART bytes
     sample A0..A7 P [N]        -> N (default 1) sample periods with these ADC counts
     samples N A0..A8 A0..A8 ...-> N samples with their own counts; after each sample t:
                                   "d T D" (a determinant), "s T STATE" (state changed),
                                   "v T ANGLE PULSE" (commanded angle changed)
     poll [N]                   -> N background passes (EEPROM writes)
     tick A0..A7 P              -> one sample period with these ADC counts and one background pass, as
                                   the board's main loop runs them -> servo US (the pulse the HAL
                                   drives now, -1 before the first): a board stepped 1 ms at a time
     pressure 0|1               -> the next boot has a pressure sensor or not
     eeprom_broken 0|1          -> make EEPROM writes fail or work
     eeprom_erase               -> all 0xFF
     eeprom_cut N               -> the power fails during the (N+1)th EEPROM write from now: that byte
                                   is torn, later writes are lost, until "boot" (-1: never)
     eeprom_peek ADDR N         -> eeprom HEX (N bytes from ADDR)
     eeprom_writes              -> writes N (EEPROM byte writes since the program started)
     eeprom_poke ADDR VALUE     -> corrupt one byte
     eeprom_poke_all HEX        -> the EEPROM's first bytes become HEX (a whole image, from tests)
     state                      -> state S angle A servo US compensations C time T
     rxraw HEX                  -> bytes into a stand-alone receiver: "f ID SEQ FLAGS HEX" per frame, then
                                   "rxstats OK BAD_CRC BAD_COBS OVERSIZE TRUNCATED UNKNOWN" (cumulative)
   After each command the bytes the firmware sent come as "tx HEX" (if any). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gs_app.h"
#include "gs_calib.h"
#include "gs_cobs.h"
#include "gs_crc.h"
#include "gs_fixed.h"
#include "gs_frame.h"
#include "native_hal.h"

static int unhex(const char *s, uint8_t *out, int cap)
{
    int n = 0;
    if (s == NULL)
        return 0;
    size_t len = strlen(s);
    if (len % 2)
        return -1;
    for (size_t i = 0; i < len; i += 2) {
        unsigned v;
        if (n >= cap || sscanf(s + i, "%2x", &v) != 1)
            return -1;
        out[n++] = (uint8_t)v;
    }
    return n;
}

static void puthex(const uint8_t *b, int n)
{
    for (int i = 0; i < n; i++)
        printf("%02x", b[i]);
}

static void flush_tx(void)
{
    if (native_tx_len) {
        printf("tx ");
        puthex(native_tx, native_tx_len);
        printf("\n");
        native_tx_len = 0;
    }
}

static uint8_t last_state;
static uint8_t pressure_sensor = 1;
static long last_angle = -1;

/* One sample, then what changed: the scenario vectors' determinants, states and servo lists. */
static void sample_and_report(const uint16_t adc[GS_FSR_CHANNELS + 1])
{
    uint32_t t = gs_app.now_ms;
    gs_app_sample(adc);
    while (gs_app_flush()) {
    }
    if (gs_app.grip.det_produced)
        printf("d %lu %lu\n", (unsigned long)t, (unsigned long)gs_detector_value(&gs_app.grip.det));
    if (gs_app.grip.state != last_state) {
        last_state = gs_app.grip.state;
        printf("s %lu %u\n", (unsigned long)t, last_state);
    }
    long angle = gs_app.grip.angle_valid ? (long)gs_app.grip.angle : -1L;
    if (angle != last_angle) {
        last_angle = angle;
        printf("v %lu %ld %u\n", (unsigned long)t, angle, gs_servo_pulse_us(gs_app.grip.angle));
    }
}

static long arg(char **save, long def)
{
    char *t = strtok_r(NULL, " \t\r\n", save);
    return t ? strtol(t, NULL, 0) : def;
}

static void command(char *line)
{
    static uint8_t buf[1 << 16], out[1 << 16];
    char *save = NULL;
    char *cmd = strtok_r(line, " \t\r\n", &save);
    if (cmd == NULL)
        return;
    if (!strcmp(cmd, "crc")) {
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
        printf("crc %04x\n", n < 0 ? 0 : gs_crc16_update(0, buf, (uint16_t)n));
    } else if (!strcmp(cmd, "cobs_encode") || !strcmp(cmd, "cobs_decode")) {
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
        long cap = arg(&save, 65535);
        struct gs_cobs_result r = cmd[5] == 'e' ? gs_cobs_encode(out, (uint16_t)cap, buf, (uint16_t)n)
                                                : gs_cobs_decode(out, (uint16_t)cap, buf, (uint16_t)n);
        printf("cobs ");
        puthex(out, r.out_len);
        printf(" %u\n", r.status);
    } else if (!strcmp(cmd, "codec")) {
        long id = arg(&save, 0);
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, 255);
        union gs_message m;
        int8_t r = n < 0 ? GS_DECODE_BAD_LENGTH : gs_decode_payload((uint8_t)id, &m, buf, (uint8_t)n);
        if (r != GS_DECODE_OK) {
            printf("codec err %d\n", r);
        } else {
            uint8_t len = gs_encode_payload((uint8_t)id, &m, out);
            printf("codec ok ");
            puthex(out, len);
            printf("\n");
        }
    } else if (!strcmp(cmd, "udiv")) {
        long num = arg(&save, 0), den = arg(&save, 1);
        printf("udiv %u %lu\n", gs_udiv_q16((uint32_t)num, (uint16_t)den), (unsigned long)((uint32_t)num / (uint16_t)den));
    } else if (!strcmp(cmd, "above")) {
        static struct gs_detector det;
        gs_detector_clear(&det);
        det.re = (int32_t)arg(&save, 0);
        det.im = (int32_t)arg(&save, 0);
        det.window = det.filled = (uint8_t)arg(&save, 8);
        uint32_t t = (uint32_t)arg(&save, 5000);
        printf("above %u %lu\n", gs_detector_above(&det, t), (unsigned long)gs_detector_value(&det));
    } else if (!strcmp(cmd, "calib")) {
        static struct gs_calib cal;
        for (int i = 0; i < GS_CALIBRATION_KNOTS; i++)
            cal.ch[0].adc[i] = (uint16_t)arg(&save, 0);
        for (int i = 0; i < GS_CALIBRATION_KNOTS; i++)
            cal.ch[0].force_mn[i] = (uint16_t)arg(&save, 0);
        if (gs_calib_check(&cal.ch[0])) {
            printf("error calib: invalid table\n");
        } else {
            gs_calib_prepare(&cal, 0);
            printf("calib");
            for (char *t = strtok_r(NULL, " \t\r\n", &save); t; t = strtok_r(NULL, " \t\r\n", &save))
                printf(" %u", gs_calib_force_fast(&cal, 0, (uint16_t)strtol(t, NULL, 0)));
            printf("\n");
        }
    } else if (!strcmp(cmd, "frame")) {
        long id = arg(&save, 0), seq = arg(&save, 0), flags = arg(&save, 0);
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, 255);
        uint8_t len = n < 0 ? 0 : gs_frame_encode((uint8_t)id, (uint8_t)seq, (uint8_t)flags, buf, (uint8_t)n, out);
        printf("frame ");
        puthex(out, len);
        printf("\n");
    } else if (!strcmp(cmd, "boot")) {
        uint8_t cause = (uint8_t)arg(&save, GS_RESET_CAUSE_POWER_ON);
        /* As the AVR board's .noinit record: the pulse survives any reset but power-on. */
        int32_t held = cause == GS_RESET_CAUSE_POWER_ON ? -1 : native_servo_us;
        native_hal_reset();
        native_eeprom_cut = -1; /* power is back */
        last_state = GS_GRIP_STATE_OPEN;
        last_angle = -1;
        native_servo_us = held;
        gs_app_init(cause, GS_BOARD_NATIVE, pressure_sensor ? GS_BUILD_OPTION_PRESSURE_SENSOR : 0);
        if (held >= 0)
            gs_app_resume_pulse((uint16_t)held);
    } else if (!strcmp(cmd, "pressure")) {
        pressure_sensor = (uint8_t)arg(&save, 1);
    } else if (!strcmp(cmd, "rx")) {
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
        for (int i = 0; i < n; i++)
            gs_app_rx_byte(buf[i]);
        if (n < 0)
            printf("error bad hex\n");
    } else if (!strcmp(cmd, "sample")) {
        uint16_t adc[GS_FSR_CHANNELS + 1];
        for (int i = 0; i <= GS_FSR_CHANNELS; i++)
            adc[i] = (uint16_t)arg(&save, 0);
        long n = arg(&save, 1);
        for (long i = 0; i < n; i++) {
            gs_app_sample(adc);
            while (gs_app_flush()) {
            }
            flush_tx();
        }
    } else if (!strcmp(cmd, "tick")) {
        uint16_t adc[GS_FSR_CHANNELS + 1];
        for (int i = 0; i <= GS_FSR_CHANNELS; i++)
            adc[i] = (uint16_t)arg(&save, 0);
        gs_app_sample(adc);
        while (gs_app_flush()) {
        }
        gs_app_poll();
        printf("servo %ld\n", (long)native_servo_us);
    } else if (!strcmp(cmd, "poll")) {
        long n = arg(&save, 1);
        for (long i = 0; i < n; i++)
            gs_app_poll();
    } else if (!strcmp(cmd, "eeprom_broken")) {
        native_eeprom_broken = (uint8_t)arg(&save, 1);
    } else if (!strcmp(cmd, "eeprom_cut")) {
        native_eeprom_cut = (int32_t)arg(&save, -1);
    } else if (!strcmp(cmd, "eeprom_peek")) {
        long a = arg(&save, 0), n = arg(&save, 1);
        if (a < 0 || n < 0 || a + n > NATIVE_EEPROM_SIZE) {
            printf("error eeprom_peek: range outside 0..%d\n", NATIVE_EEPROM_SIZE);
        } else {
            printf("eeprom ");
            puthex(native_eeprom + a, (int)n);
            printf("\n");
        }
    } else if (!strcmp(cmd, "eeprom_poke_all")) {
        if (unhex(strtok_r(NULL, " \t\r\n", &save), native_eeprom, NATIVE_EEPROM_SIZE) < 0)
            printf("error eeprom_poke_all: bad hex or longer than %d bytes\n", NATIVE_EEPROM_SIZE);
    } else if (!strcmp(cmd, "eeprom_writes")) {
        printf("writes %lu\n", (unsigned long)native_eeprom_writes);
    } else if (!strcmp(cmd, "eeprom_erase")) {
        memset(native_eeprom, 0xFF, sizeof native_eeprom);
    } else if (!strcmp(cmd, "eeprom_poke")) {
        long a = arg(&save, 0), v = arg(&save, 0);
        if (a >= 0 && a < NATIVE_EEPROM_SIZE)
            native_eeprom[a] = (uint8_t)v;
    } else if (!strcmp(cmd, "state")) {
        printf("state %u angle %ld servo %ld compensations %u time %lu\n", gs_app.grip.state,
               gs_app.grip.angle_valid ? (long)gs_app.grip.angle : -1L, (long)native_servo_us,
               gs_app.grip.compensations, (unsigned long)gs_app.now_ms);
    } else if (!strcmp(cmd, "rxraw")) {
        static struct gs_rx rx;
        static uint8_t rx_ready;
        if (!rx_ready) {
            gs_rx_init(&rx);
            rx_ready = 1;
        }
        int n = unhex(strtok_r(NULL, " \t\r\n", &save), buf, sizeof buf);
        for (int i = 0; i < n; i++) {
            struct gs_frame f;
            uint8_t r = gs_rx_byte(&rx, buf[i], &f);
            if (r == GS_RX_FRAME || r == GS_RX_UNKNOWN) {
                printf("f %u %u %u ", f.id, f.seq, f.flags);
                puthex(f.payload, f.len);
                printf("\n");
            }
        }
        const struct gs_rx_stats *st = &rx.stats;
        printf("rxstats %lu %lu %lu %lu %lu %lu\n", (unsigned long)st->frames_ok, (unsigned long)st->bad_crc,
               (unsigned long)st->bad_cobs, (unsigned long)st->oversize, (unsigned long)st->truncated,
               (unsigned long)st->unknown_id);
    } else if (!strcmp(cmd, "samples")) {
        long n = arg(&save, 0);
        for (long k = 0; k < n; k++) {
            uint16_t adc[GS_FSR_CHANNELS + 1];
            for (int i = 0; i <= GS_FSR_CHANNELS; i++)
                adc[i] = (uint16_t)arg(&save, 0);
            sample_and_report(adc);
            flush_tx(); /* the UART drains 100 bytes per sample at 1 Mbaud: more than the core sends */
        }
    } else {
        printf("error unknown command %s\n", cmd);
    }
    flush_tx();
}

int main(void)
{
    static char line[1 << 20];
    memset(native_eeprom, 0xFF, sizeof native_eeprom);
    native_hal_reset();
    while (fgets(line, sizeof line, stdin)) {
        command(line);
        printf(".\n");
        fflush(stdout);
    }
    return 0;
}
