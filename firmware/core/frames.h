/* Serial frames: header + payload + CRC-16, COBS-encoded, 0x00-delimited (docs/protocol.md). Layouts
 * come from wire_format.h, which is generated from the host's Python codec. */
#ifndef SAS_FRAMES_H
#define SAS_FRAMES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "cobs.h"
#include "wire_format.h"

/* Longest frame on the wire: COBS of the longest body plus the delimiter. */
#define SAS_MAX_WIRE_BYTES (SAS_COBS_MAX_ENCODED(SAS_MAX_BODY_BYTES) + 1u)

typedef struct {
    uint8_t type;
    uint16_t seq;
    uint32_t device_time_us;
    uint8_t payload_len;
    uint8_t payload[SAS_MAX_PAYLOAD_BYTES];
} sas_frame_t;

/* Payload size of a known frame type, or -1 for a type this protocol version does not define. */
int sas_payload_bytes(uint8_t type);

/* The wire bytes of a frame (COBS of header + payload + CRC, then 0x00) into wire, which must hold
 * SAS_MAX_WIRE_BYTES; returns their count. payload_len must be the type's payload size. */
size_t sas_frame_encode(uint8_t type, uint16_t seq, uint32_t device_time_us, const uint8_t *payload,
                        size_t payload_len, uint8_t *wire);

/* Decodes one segment (the bytes between two delimiters). On failure returns false with *why set, checked
 * in the host decoder's order: BAD_COBS, TOO_SHORT, BAD_CRC, BAD_VERSION, UNKNOWN_TYPE, BAD_LENGTH.
 * *type_byte receives the frame's type byte whenever the CRC held (for the BAD_COMMAND report). */
bool sas_frame_decode(const uint8_t *segment, size_t n, sas_frame_t *out, enum sas_rx_error *why,
                      uint8_t *type_byte);

/* Streaming receiver: splits a byte stream at 0x00 and drops runs longer than SAS_MAX_FRAME_BYTES. */
typedef struct {
    uint8_t buf[SAS_MAX_FRAME_BYTES];
    uint8_t len;
    bool discarding; /* an oversized run, already counted, until the next delimiter */
} sas_receiver_t;

typedef enum {
    SAS_RX_NONE = 0,     /* byte buffered, nothing complete */
    SAS_RX_SEGMENT = 1,  /* a segment is complete in buf[0..len) (call sas_receiver_done afterwards) */
    SAS_RX_OVERFLOW = 2, /* a run grew past SAS_MAX_FRAME_BYTES: count one OVERSIZE */
} sas_rx_result_t;

void sas_receiver_init(sas_receiver_t *rx);
sas_rx_result_t sas_receiver_push(sas_receiver_t *rx, uint8_t byte);
void sas_receiver_done(sas_receiver_t *rx);

#endif
