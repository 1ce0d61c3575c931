/* COBS encode/decode with cobs-c style status flags (a length alone cannot tell empty from error). */
#ifndef GS_COBS_H
#define GS_COBS_H

#include <stdint.h>

#define GS_COBS_OK 0x00
#define GS_COBS_NULL_POINTER 0x01
#define GS_COBS_OUT_BUFFER_OVERFLOW 0x02
#define GS_COBS_ZERO_BYTE_IN_INPUT 0x04
#define GS_COBS_INPUT_TOO_SHORT 0x08

struct gs_cobs_result {
    uint16_t out_len;
    uint8_t status;
};

/* Encodes like the Python `cobs` package: a 254-byte run at the very end gets no trailing 0x01. */
struct gs_cobs_result gs_cobs_encode(uint8_t *dst, uint16_t dst_len, const uint8_t *src, uint16_t src_len);
struct gs_cobs_result gs_cobs_decode(uint8_t *dst, uint16_t dst_len, const uint8_t *src, uint16_t src_len);

#endif
