/* Servo PWM on D11 (OC1A, PB5) from Timer1: mode 14, ICR1 = 39999, /8 -> 50 Hz, OCR1A = 2 x pulse us - 1. */
#include <avr/interrupt.h>
#include <avr/io.h>

#include "gs_board.h"
#include "gs_hal.h"

static volatile uint16_t next_ocr;      /* 0 = nothing new */

void gs_board_servo_init(void)
{
    /* The pin stays an input (no pulses, the servo does not move) until the first command. */
    TCCR1A = (uint8_t)((1 << COM1A1) | (1 << WGM11));
    TCCR1B = (uint8_t)((1 << WGM13) | (1 << WGM12) | (1 << CS11));
    ICR1 = 39999;
    OCR1A = 0;
    OCR1B = 5100;   /* 2.55 ms into the period: every pulse (<= 2.5 ms) is over */
    TIMSK1 = (uint8_t)(1 << OCIE1B);
}

/* Once per 20 ms period, after the pulse has ended: the new width applies from the next pulse, so no
   pulse is ever cut short or doubled by a write in mid-pulse (the hardware buffers OCR1A in this mode,
   simavr 1.6 does not), and the first pulse after reset is a whole one. Compare B rather than the
   overflow interrupt: simavr 1.6 raises TOV1 without end in mode 14. */
ISR(TIMER1_COMPB_vect)
{
    uint16_t v = next_ocr;
    if (v) {
        OCR1A = v;
        next_ocr = 0;
        DDRB |= (uint8_t)(1 << DDB5);
    }
}

void gs_hal_servo_pulse_us(uint16_t pulse_us)
{
    if (pulse_us < 500) pulse_us = 500;
    if (pulse_us > 2500) pulse_us = 2500;
    /* Fast PWM holds the pin high for OCR1A + 1 ticks of 0.5 us. */
    uint16_t v = (uint16_t)(2 * pulse_us - 1);
    uint8_t sreg = SREG;
    cli();
    if ((DDRB & (1 << DDB5)) && TCNT1 > 5100) {
        OCR1A = v;          /* this period's pulse is over: the next one takes the new width */
        next_ocr = 0;
    } else {
        next_ocr = v;       /* a pulse may be running: the compare-B interrupt applies it after its end */
    }
    SREG = sreg;
}
