/* Frame layer: header + payload + CRC-16 (LE), COBS-encoded, ended by 0x00; receiver and encoder. */
#ifndef GS_FRAME_H
#define GS_FRAME_H

#include <stdint.h>

#include "gs_protocol.h"

/* Receive counters as protocol/README.md defines them (the link_stats message carries them). */
struct gs_rx_stats {
    uint32_t frames_ok;
    uint32_t bad_crc;
    uint32_t bad_cobs;
    uint32_t oversize;
    uint32_t truncated;
    uint32_t unknown_id;
};

/* A frame that passed COBS and CRC: the payload points into the receiver's buffer. */
struct gs_frame {
    uint8_t id;
    uint8_t seq;
    uint8_t flags;
    uint8_t len;
    const uint8_t *payload;
};

#define GS_RX_NONE 0      /* nothing complete yet (or an empty frame) */
#define GS_RX_FRAME 1     /* a frame is ready in *out */
#define GS_RX_ERROR 2     /* a frame was dropped and counted */
#define GS_RX_UNKNOWN 3   /* a valid frame whose id is not a request: counted, *out filled so it can be nak'ed */

struct gs_rx {
    uint8_t enc[GS_MAX_ENCODED];
    uint8_t dec[GS_MAX_FRAME];
    uint8_t enc_len;
    uint8_t overflow; /* dropping bytes until the next delimiter */
    struct gs_rx_stats stats;
};

void gs_rx_init(struct gs_rx *rx);
/* Feed one byte; returns GS_RX_*. A frame stays valid until the next call. */
uint8_t gs_rx_byte(struct gs_rx *rx, uint8_t byte, struct gs_frame *out);

/* Encode one frame into out (capacity GS_MAX_ENCODED + 1); returns its length with the 0x00, or 0 if too long. */
uint8_t gs_frame_encode(uint8_t id, uint8_t seq, uint8_t flags, const uint8_t *payload, uint8_t len,
                        uint8_t *out);

#endif
