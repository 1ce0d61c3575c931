/* Fixed-point helpers for the AVR: where constant tables live, and a fast exact division. */
#ifndef GS_FIXED_H
#define GS_FIXED_H

#include <stdint.h>

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define GS_ROM PROGMEM
#define gs_rom_i16(p) ((int16_t)pgm_read_word(p))
#define gs_rom_u16(p) ((uint16_t)pgm_read_word(p))
#else
#define GS_ROM
#define gs_rom_i16(p) (*(p))
#define gs_rom_u16(p) (*(p))
#endif

/* 24-bit integers where the values provably fit: a quarter less work per operation on the 8-bit AVR. */
#if defined(__AVR__)
typedef __int24 gs_i24;
typedef __uint24 gs_u24;
#else
typedef int32_t gs_i24;
typedef uint32_t gs_u24;
#endif

/* floor(num / den) when the quotient is known to be < 2^16: 16 steps of shift-and-subtract instead of
   avr-gcc's 32-bit division (about 650 cycles on the ATmega2560, three times this). The callers prove
   the bound; gs_native's `udiv` command checks the result against C's `/`. */
static inline uint16_t gs_udiv_q16(uint32_t num, uint16_t den)
{
    gs_u24 rem = (gs_u24)(num >> 16); /* < den because the quotient is < 2^16; below 2 den < 2^17 after a shift */
    uint16_t low = (uint16_t)num, q = 0;
    for (uint8_t i = 0; i < 16; i++) {
        rem = (gs_u24)((rem << 1) | (low >> 15));
        low = (uint16_t)(low << 1);
        q = (uint16_t)(q << 1);
        if (rem >= den) {
            rem -= den;
            q |= 1;
        }
    }
    return q;
}

#endif
