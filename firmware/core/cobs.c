#include "cobs.h"

size_t sas_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0; /* where the current block's code byte goes */
    size_t w = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = w++;
            code = 1;
        } else {
            out[w++] = in[i];
            if (++code == 0xFF) { /* a full run of 254 bytes: close it, start a new block */
                out[code_at] = code;
                code_at = w++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return w;
}

bool sas_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t out_max, size_t *out_n)
{
    size_t r = 0, w = 0;
    if (n == 0) {
        return false;
    }
    while (r < n) {
        uint8_t code = in[r];
        if (code == 0 || r + code > n) {
            return false;
        }
        r++;
        for (uint8_t k = 1; k < code; k++) {
            if (in[r] == 0 || w >= out_max) {
                return false;
            }
            out[w++] = in[r++];
        }
        /* a full run carries no zero; neither does the last block (its zero is the virtual one) */
        if (code != 0xFF && r < n) {
            if (w >= out_max) {
                return false;
            }
            out[w++] = 0;
        }
    }
    *out_n = w;
    return true;
}
