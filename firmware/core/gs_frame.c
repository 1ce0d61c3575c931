/* The frame receiver drops what it cannot hold and counts every kind of error (PacketSerial's lesson). */
#include "gs_frame.h"

#include <string.h>

#include "gs_cobs.h"
#include "gs_crc.h"

void gs_rx_init(struct gs_rx *rx)
{
    memset(rx, 0, sizeof *rx);
}

static uint8_t finish(struct gs_rx *rx, struct gs_frame *out)
{
    if (rx->overflow) {
        rx->overflow = 0;
        rx->enc_len = 0;
        rx->stats.oversize++;
        return GS_RX_ERROR;
    }
    if (rx->enc_len == 0)
        return GS_RX_NONE; /* padding or a resync delimiter */
    struct gs_cobs_result r = gs_cobs_decode(rx->dec, sizeof rx->dec, rx->enc, rx->enc_len);
    rx->enc_len = 0;
    if (r.status != GS_COBS_OK) {
        rx->stats.bad_cobs++;
        return GS_RX_ERROR;
    }
    if (r.out_len < GS_HEADER_SIZE + GS_CRC_SIZE) {
        rx->stats.truncated++;
        return GS_RX_ERROR;
    }
    uint8_t body = (uint8_t)(r.out_len - GS_CRC_SIZE);
    uint16_t got = (uint16_t)(rx->dec[body] | ((uint16_t)rx->dec[body + 1] << 8));
    if (gs_crc16_update(0, rx->dec, body) != got) {
        rx->stats.bad_crc++;
        return GS_RX_ERROR;
    }
    out->id = rx->dec[0];
    out->seq = rx->dec[1];
    out->flags = rx->dec[2];
    out->len = (uint8_t)(body - GS_HEADER_SIZE);
    out->payload = rx->dec + GS_HEADER_SIZE;
    /* Only requests are valid here: a firmware-to-host id arriving is a loopback or a crossed wire. */
    if (out->id >= 0x80 || !gs_message_known(out->id)) {
        rx->stats.unknown_id++;
        return GS_RX_UNKNOWN;
    }
    rx->stats.frames_ok++;
    return GS_RX_FRAME;
}

uint8_t gs_rx_byte(struct gs_rx *rx, uint8_t byte, struct gs_frame *out)
{
    if (byte == 0)
        return finish(rx, out);
    if (rx->overflow)
        return GS_RX_NONE;
    if (rx->enc_len >= sizeof rx->enc) {
        rx->overflow = 1;
        rx->enc_len = 0;
        return GS_RX_NONE;
    }
    rx->enc[rx->enc_len++] = byte;
    return GS_RX_NONE;
}

uint8_t gs_frame_encode(uint8_t id, uint8_t seq, uint8_t flags, const uint8_t *payload, uint8_t len,
                        uint8_t *out)
{
    uint8_t raw[GS_MAX_FRAME];
    if (len > GS_MAX_PAYLOAD)
        return 0;
    raw[0] = id;
    raw[1] = seq;
    raw[2] = flags;
    if (len)
        memcpy(raw + GS_HEADER_SIZE, payload, len);
    uint8_t body = (uint8_t)(GS_HEADER_SIZE + len);
    uint16_t crc = gs_crc16_update(0, raw, body);
    raw[body] = (uint8_t)crc;
    raw[body + 1] = (uint8_t)(crc >> 8);
    struct gs_cobs_result r = gs_cobs_encode(out, GS_MAX_ENCODED, raw, (uint16_t)(body + GS_CRC_SIZE));
    if (r.status != GS_COBS_OK)
        return 0;
    out[r.out_len] = 0;
    return (uint8_t)(r.out_len + 1);
}
