/* COBS (Cheshire & Baker) for the frame layer; matches the Python `cobs` package byte for byte. */
#include "gs_cobs.h"

#include <stddef.h>

struct gs_cobs_result gs_cobs_encode(uint8_t *dst, uint16_t dst_len, const uint8_t *src, uint16_t src_len)
{
    struct gs_cobs_result r = {0, GS_COBS_OK};
    if (dst == NULL || (src == NULL && src_len)) {
        r.status = GS_COBS_NULL_POINTER;
        return r;
    }
    if (dst_len == 0) {
        r.status = GS_COBS_OUT_BUFFER_OVERFLOW;
        return r;
    }
    uint16_t code_at = 0, w = 1;
    uint8_t code = 1;
    uint8_t open = 1; /* a code byte is reserved at code_at */
    for (uint16_t i = 0; i < src_len; i++) {
        uint8_t b = src[i];
        if (b) {
            if (w >= dst_len) { r.status |= GS_COBS_OUT_BUFFER_OVERFLOW; break; }
            dst[w++] = b;
            code++;
        }
        if (b == 0 || code == 0xFF) {
            dst[code_at] = code;
            code = 1;
            open = 0;
            /* A full 254-byte block that ends the input needs no new block (no trailing 0x01). */
            if (b == 0 || i + 1 < src_len) {
                if (w >= dst_len) { r.status |= GS_COBS_OUT_BUFFER_OVERFLOW; break; }
                code_at = w++;
                open = 1;
            }
        }
    }
    if (open)
        dst[code_at] = code;
    r.out_len = w;
    return r;
}

struct gs_cobs_result gs_cobs_decode(uint8_t *dst, uint16_t dst_len, const uint8_t *src, uint16_t src_len)
{
    struct gs_cobs_result r = {0, GS_COBS_OK};
    if (dst == NULL || (src == NULL && src_len)) {
        r.status = GS_COBS_NULL_POINTER;
        return r;
    }
    uint16_t i = 0, w = 0;
    while (i < src_len) {
        uint8_t code = src[i++];
        if (code == 0) {
            r.status |= GS_COBS_ZERO_BYTE_IN_INPUT;
            break;
        }
        for (uint8_t k = 1; k < code; k++) {
            if (i >= src_len) {
                r.status |= GS_COBS_INPUT_TOO_SHORT;
                r.out_len = w;
                return r;
            }
            uint8_t b = src[i++];
            if (b == 0) {
                r.status |= GS_COBS_ZERO_BYTE_IN_INPUT;
                r.out_len = w;
                return r;
            }
            if (w >= dst_len) {
                r.status |= GS_COBS_OUT_BUFFER_OVERFLOW;
                r.out_len = w;
                return r;
            }
            dst[w++] = b;
        }
        if (code != 0xFF && i < src_len) {
            if (w >= dst_len) {
                r.status |= GS_COBS_OUT_BUFFER_OVERFLOW;
                break;
            }
            dst[w++] = 0;
        }
    }
    r.out_len = w;
    return r;
}
