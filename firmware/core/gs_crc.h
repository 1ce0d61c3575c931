/* CRC-16/XMODEM (poly 0x1021, init 0, no reflection, xorout 0; check "123456789" = 0x31C3). */
#ifndef GS_CRC_H
#define GS_CRC_H

#include <stdint.h>

uint16_t gs_crc16_update(uint16_t crc, const uint8_t *data, uint16_t len);

#endif
