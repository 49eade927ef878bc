/* Checksum, sealing, checking and the counter rule of the bridge's CAN frames; see sas_can.h. */
#include "sas_can.h"

/* CRC-8 of each 4-bit value shifted through polynomial 0x1D: two lookups per byte, 16 bytes of flash
 * (the same table as rig/protocol/crc.py's _TABLE8). */
static const uint8_t crc8_nibble_table[16] = {
    0x00u, 0x1Du, 0x3Au, 0x27u, 0x74u, 0x69u, 0x4Eu, 0x53u,
    0xE8u, 0xF5u, 0xD2u, 0xCFu, 0x9Cu, 0x81u, 0xA6u, 0xBBu,
};

static uint8_t crc8_step(uint8_t crc, uint8_t byte)
{
    crc ^= byte;
    crc = (uint8_t)((uint8_t)(crc << 4) ^ crc8_nibble_table[crc >> 4]);
    crc = (uint8_t)((uint8_t)(crc << 4) ^ crc8_nibble_table[crc >> 4]);
    return crc;
}

uint8_t sas_can_crc8(const uint8_t *bytes, size_t n)
{
    uint8_t crc = 0xFFu;
    for (size_t i = 0; i < n; i++) {
        crc = crc8_step(crc, bytes[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

uint8_t sas_can_checksum(uint16_t id, const uint8_t data[SAS_CAN_FRAME_LENGTH])
{
    uint8_t crc = 0xFFu;
    for (size_t i = 0; i < SAS_CAN_CHECKSUM_BYTE; i++) {
        crc = crc8_step(crc, data[i]);
    }
    crc = crc8_step(crc, (uint8_t)(id & 0xFFu));
    return (uint8_t)(crc ^ 0xFFu);
}

void sas_can_seal(uint16_t id, uint8_t data[SAS_CAN_FRAME_LENGTH], uint8_t counter)
{
    data[SAS_CAN_COUNTER_BYTE] = (uint8_t)((data[SAS_CAN_COUNTER_BYTE] & (uint8_t)~SAS_CAN_COUNTER_MASK)
                                           | (counter & SAS_CAN_COUNTER_MASK));
    data[SAS_CAN_CHECKSUM_BYTE] = sas_can_checksum(id, data);
}

enum sas_can_check sas_can_check(uint16_t id, const uint8_t *data, size_t length)
{
    if (length != SAS_CAN_FRAME_LENGTH || data == NULL) {
        return SAS_CAN_BAD_LENGTH;
    }
    if (data[SAS_CAN_CHECKSUM_BYTE] != sas_can_checksum(id, data)) {
        return SAS_CAN_BAD_CRC;
    }
    return SAS_CAN_OK;
}

void sas_can_counter_tracker_reset(struct sas_can_counter_tracker *tracker)
{
    tracker->has_last = false;
    tracker->last = 0u;
    tracker->received = 0u;
    tracker->missed = 0u;
    tracker->duplicates = 0u;
}

bool sas_can_counter_tracker_update(struct sas_can_counter_tracker *tracker, uint8_t counter,
                                    struct sas_can_counter_step *step)
{
    step->missed = 0u;
    step->duplicate = false;
    if (counter >= SAS_CAN_COUNTER_MODULUS) {
        return false;
    }
    tracker->received++;
    const bool first = !tracker->has_last;
    const uint8_t previous = tracker->last;
    tracker->has_last = true;
    tracker->last = counter;
    if (first) {
        return true;
    }
    const uint8_t delta = (uint8_t)((uint8_t)(counter - previous) & SAS_CAN_COUNTER_MASK);
    if (delta == 0u) {
        tracker->duplicates++;
        step->duplicate = true;
        return true;
    }
    step->missed = (uint8_t)(delta - 1u);
    tracker->missed += step->missed;
    return true;
}
