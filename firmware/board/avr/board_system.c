/* Reset cause, watchdog and EEPROM access for the ATmega2560. */
#include <avr/eeprom.h>
#include <avr/io.h>
#include <avr/wdt.h>

#include "gs_board.h"
#include "gs_hal.h"
#include "gs_protocol.h"

static uint8_t saved_mcusr __attribute__((section(".noinit")));

/* Runs before the C runtime and the Arduino core: after a watchdog reset the watchdog stays armed at
   its shortest period, so it must be stopped before anything slow runs, and MCUSR read before it is cleared. */
void gs_board_early(void) __attribute__((naked, used, section(".init3")));
void gs_board_early(void)
{
    saved_mcusr = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

uint8_t gs_board_reset_cause(void)
{
    if (saved_mcusr & (1 << WDRF)) return GS_RESET_CAUSE_WATCHDOG;
    if (saved_mcusr & (1 << BORF)) return GS_RESET_CAUSE_BROWN_OUT;
    if (saved_mcusr & (1 << EXTRF)) return GS_RESET_CAUSE_EXTERNAL;
    if (saved_mcusr & (1 << PORF)) return GS_RESET_CAUSE_POWER_ON;
    return GS_RESET_CAUSE_UNKNOWN;
}

uint8_t gs_board_simulated(void)
{
    /* D4 = PG5 with its pull-up: reads 1 on a real board with nothing attached. */
    DDRG &= (uint8_t)~(1 << DDG5);
    PORTG |= (uint8_t)(1 << PG5);
    for (volatile uint8_t i = 0; i < 10; i++) {
    }
    return (PING & (1 << PING5)) ? 0 : 1;
}

uint8_t gs_hal_eeprom_read(uint16_t addr)
{
    return eeprom_read_byte((const uint8_t *)addr);
}

uint8_t gs_hal_eeprom_ready(void)
{
    return eeprom_is_ready() ? 1 : 0;
}

void gs_hal_eeprom_write(uint16_t addr, uint8_t value)
{
    eeprom_write_byte((uint8_t *)addr, value); /* returns once started; the caller polls ready */
}
