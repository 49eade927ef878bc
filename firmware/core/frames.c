#include "frames.h"

#include "crc16.h"

int sas_payload_bytes(uint8_t type)
{
    switch (type) {
    case SAS_TYPE_HELLO: return (int)SAS_HELLO_PAYLOAD_BYTES;
    case SAS_TYPE_HELLO_REPLY: return (int)SAS_HELLO_REPLY_PAYLOAD_BYTES;
    case SAS_TYPE_SAMPLE: return (int)SAS_SAMPLE_PAYLOAD_BYTES;
    case SAS_TYPE_COMMAND: return (int)SAS_COMMAND_PAYLOAD_BYTES;
    case SAS_TYPE_HEARTBEAT: return (int)SAS_HEARTBEAT_PAYLOAD_BYTES;
    case SAS_TYPE_STATUS: return (int)SAS_STATUS_PAYLOAD_BYTES;
    case SAS_TYPE_FAULT: return (int)SAS_FAULT_PAYLOAD_BYTES;
    default: return -1;
    }
}

size_t sas_frame_encode(uint8_t type, uint16_t seq, uint32_t device_time_us, const uint8_t *payload,
                        size_t payload_len, uint8_t *wire)
{
    uint8_t body[SAS_MAX_BODY_BYTES];
    size_t n = SAS_HEADER_BYTES + payload_len;
    body[SAS_HEADER_OFF_VERSION] = (uint8_t)SAS_PROTOCOL_VERSION;
    body[SAS_HEADER_OFF_TYPE] = type;
    sas_put_u16(body + SAS_HEADER_OFF_SEQ, seq);
    sas_put_u32(body + SAS_HEADER_OFF_DEVICE_TIME_US, device_time_us);
    for (size_t i = 0; i < payload_len; i++) {
        body[SAS_HEADER_BYTES + i] = payload[i];
    }
    sas_put_u16(body + n, sas_crc16(body, n));
    size_t w = sas_cobs_encode(body, n + SAS_CRC_BYTES, wire);
    wire[w++] = 0;
    return w;
}

bool sas_frame_decode(const uint8_t *segment, size_t n, sas_frame_t *out, enum sas_rx_error *why,
                      uint8_t *type_byte)
{
    uint8_t body[SAS_MAX_FRAME_BYTES];
    size_t len;
    if (!sas_cobs_decode(segment, n, body, sizeof body, &len)) {
        *why = SAS_RX_BAD_COBS;
        return false;
    }
    if (len < SAS_HEADER_BYTES + SAS_CRC_BYTES) {
        *why = SAS_RX_TOO_SHORT;
        return false;
    }
    size_t covered = len - SAS_CRC_BYTES;
    if (sas_get_u16(body + covered) != sas_crc16(body, covered)) {
        *why = SAS_RX_BAD_CRC;
        return false;
    }
    *type_byte = body[SAS_HEADER_OFF_TYPE];
    if (body[SAS_HEADER_OFF_VERSION] != SAS_PROTOCOL_VERSION) {
        *why = SAS_RX_BAD_VERSION;
        return false;
    }
    int expected = sas_payload_bytes(body[SAS_HEADER_OFF_TYPE]);
    if (expected < 0) {
        *why = SAS_RX_UNKNOWN_TYPE;
        return false;
    }
    size_t payload_len = covered - SAS_HEADER_BYTES;
    if (payload_len != (size_t)expected) {
        *why = SAS_RX_BAD_LENGTH;
        return false;
    }
    out->type = body[SAS_HEADER_OFF_TYPE];
    out->seq = sas_get_u16(body + SAS_HEADER_OFF_SEQ);
    out->device_time_us = sas_get_u32(body + SAS_HEADER_OFF_DEVICE_TIME_US);
    out->payload_len = (uint8_t)payload_len;
    for (size_t i = 0; i < payload_len; i++) {
        out->payload[i] = body[SAS_HEADER_BYTES + i];
    }
    return true;
}

void sas_receiver_init(sas_receiver_t *rx)
{
    rx->len = 0;
    rx->discarding = false;
}

sas_rx_result_t sas_receiver_push(sas_receiver_t *rx, uint8_t byte)
{
    if (byte == 0) {
        if (rx->discarding) { /* the end of an oversized run: already counted */
            rx->discarding = false;
            rx->len = 0;
            return SAS_RX_NONE;
        }
        return rx->len ? SAS_RX_SEGMENT : SAS_RX_NONE; /* empty segments are ignored */
    }
    if (rx->discarding) {
        return SAS_RX_NONE;
    }
    if (rx->len >= SAS_MAX_FRAME_BYTES) {
        rx->discarding = true;
        rx->len = 0;
        return SAS_RX_OVERFLOW;
    }
    rx->buf[rx->len++] = byte;
    return SAS_RX_NONE;
}

void sas_receiver_done(sas_receiver_t *rx)
{
    rx->len = 0;
}
