/* CRC-16/XMODEM with a 16-entry nibble table: 32 bytes of RAM on the AVR instead of 512. */
#include "gs_crc.h"

static const uint16_t nibble_table[16] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
};

uint16_t gs_crc16_update(uint16_t crc, const uint8_t *data, uint16_t len)
{
    while (len--) {
        uint8_t b = *data++;
        crc = (uint16_t)((crc << 4) ^ nibble_table[(uint8_t)((crc >> 12) ^ (b >> 4))]);
        crc = (uint16_t)((crc << 4) ^ nibble_table[(uint8_t)((crc >> 12) ^ (b & 0x0F))]);
    }
    return crc;
}
