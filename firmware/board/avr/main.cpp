// Arduino entry points for the gripper firmware: set up the board, then feed the portable core.
#include <Arduino.h>
#include <avr/wdt.h>

extern "C" {
#include "gs_app.h"
#include "gs_board.h"
}

#ifndef GS_HAVE_PRESSURE_SENSOR
#define GS_HAVE_PRESSURE_SENSOR 1
#endif

static uint16_t last_overruns;

void setup()
{
    uint8_t cause = gs_board_reset_cause();
    uint32_t options = GS_BUILD_OPTION_WATCHDOG;
    if (GS_HAVE_PRESSURE_SENSOR)
        options |= GS_BUILD_OPTION_PRESSURE_SENSOR;
    if (gs_board_simulated())
        options |= GS_BUILD_OPTION_SIMULATED;
    gs_board_uart_init();
    gs_board_servo_init();
    gs_app_init(cause, GS_BOARD_ATMEGA2560, options);
    gs_board_adc_init();
    // 250 ms: far above the longest main-loop pass (< 1 ms), far below anything a person would notice.
    wdt_enable(WDTO_250MS);
}

void loop()
{
    uint16_t s[GS_BOARD_CHANNELS];
    int16_t c;
    while ((c = gs_board_uart_getc()) >= 0)
        gs_app_rx_byte((uint8_t)c);
    if (gs_board_adc_take(s)) {
        gs_app_sample(s);
        uint16_t o = gs_board_adc_overruns();
        if (o != last_overruns) {
            last_overruns = o;
            gs_app_event(GS_EVENT_KIND_FAULT, GS_FAULT_CODE_ADC_OVERRUN, o);
        }
    }
    gs_app_poll();
    wdt_reset();
}
