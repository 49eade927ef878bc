/* Consistent Overhead Byte Stuffing (Cheshire and Baker 1999), as rig/protocol/cobs.py. */
#ifndef SAS_COBS_H
#define SAS_COBS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Bytes that sas_cobs_encode() may write for n input bytes. */
#define SAS_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)

/* Encodes n bytes into out (no 0x00 in the result, no delimiter); returns the encoded length. */
size_t sas_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);

/* Decodes one packet (without its delimiter) into out, at most out_max bytes. Returns false, leaving
 * *out_n undefined, when the packet is empty, holds a 0x00, a code runs past its end or out is too small.
 * Accepts both encodings of a packet that ends in a full 254-byte run (with and without a final 01). */
bool sas_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t out_max, size_t *out_n);

#endif
