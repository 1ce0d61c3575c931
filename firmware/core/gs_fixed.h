/* Where constant tables live: program memory on the AVR (RAM is scarce), plain const elsewhere. */
#ifndef GS_FIXED_H
#define GS_FIXED_H

#include <stdint.h>

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define GS_ROM PROGMEM
#define gs_rom_i16(p) ((int16_t)pgm_read_word(p))
#else
#define GS_ROM
#define gs_rom_i16(p) (*(p))
#endif

#endif
