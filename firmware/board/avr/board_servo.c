/* Servo PWM on D11 (OC1A, PB5) from Timer1: mode 14, ICR1 = 39999, /8 -> 50 Hz, OCR1A = 2 x pulse us - 1. */
#include <avr/io.h>

#include "gs_board.h"
#include "gs_hal.h"

void gs_board_servo_init(void)
{
    /* The pin stays an input (no pulses, the servo does not move) until the first command. */
    TCCR1A = (uint8_t)((1 << COM1A1) | (1 << WGM11));
    TCCR1B = (uint8_t)((1 << WGM13) | (1 << WGM12) | (1 << CS11));
    ICR1 = 39999;
    OCR1A = 0;
}

void gs_hal_servo_pulse_us(uint16_t pulse_us)
{
    if (pulse_us < 500) pulse_us = 500;
    if (pulse_us > 2500) pulse_us = 2500;
    /* Fast PWM holds the pin high for OCR1A + 1 ticks of 0.5 us. 16-bit write: avr-gcc writes the high
       byte first, as the datasheet requires. */
    OCR1A = (uint16_t)(2 * pulse_us - 1);
    DDRB |= (uint8_t)(1 << DDB5);
}
