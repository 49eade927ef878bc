/* What the DBC cannot express about the bridge's CAN frames (docs/protocol.md, "CAN transport"):
 * the checksum, sealing a frame before it is sent, checking one on receipt, and the rolling counter rule.
 * The signals themselves are packed and unpacked by the generated codec, sas_rig.h (cantools, from
 * rig/protocol/sas_rig.dbc). The host's counterparts are rig/protocol/can_frames.py, crc.py and
 * rolling_counter.py.
 *
 * Every frame: classic CAN, 11-bit ID, 8 data bytes; byte 6 bits 0-3 the rolling Counter, byte 7 the
 * Checksum, CRC-8/SAE-J1850 over data bytes 0-6 followed by the low byte of the ID.
 *
 * Sending:   sas_rig_<msg>_pack(data, &msg, 8); sas_can_seal(ID, data, counter);
 *            counter = sas_can_counter_next(counter);   (one counter per message type)
 * Receiving: drop extended-ID and remote frames, then sas_can_check(id, data, dlc) == SAS_CAN_OK before
 *            sas_rig_<msg>_unpack(); a tracker per message type follows the counter.
 *
 * No dynamic memory, no global state.
 */
#ifndef SAS_CAN_H
#define SAS_CAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SAS_CAN_FRAME_LENGTH 8u     /* data bytes of every frame */
#define SAS_CAN_COUNTER_BYTE 6u     /* the Counter is this byte's bits 0-3 (SAS_STATUS's Fault: bits 4-7) */
#define SAS_CAN_COUNTER_MASK 0x0Fu
#define SAS_CAN_COUNTER_MODULUS 16u
#define SAS_CAN_CHECKSUM_BYTE 7u    /* the checksum covers the other seven, then the ID's low byte */

/* CRC-8/SAE-J1850 of n bytes: poly 0x1D, init 0xFF, xorout 0xFF, not reflected (check value 0x4B for the
 * ASCII bytes "123456789"). */
uint8_t sas_can_crc8(const uint8_t *bytes, size_t n);

/* The checksum a frame with this ID must carry: CRC-8/SAE-J1850 over data[0..6], then id & 0xFF.
 * data[7] (the checksum byte itself) is not read. */
uint8_t sas_can_checksum(uint16_t id, const uint8_t data[SAS_CAN_FRAME_LENGTH]);

/* Seal a packed frame for sending: the counter (masked to 4 bits) into byte 6 bits 0-3, keeping bits 4-7,
 * then the checksum into byte 7. */
void sas_can_seal(uint16_t id, uint8_t data[SAS_CAN_FRAME_LENGTH], uint8_t counter);

/* The counter value of the next frame of the same type: counter + 1 modulo 16. */
static inline uint8_t sas_can_counter_next(uint8_t counter)
{
    return (uint8_t)((counter + 1u) & SAS_CAN_COUNTER_MASK);
}

/* The rolling counter of a received frame (byte 6 bits 0-3). */
static inline uint8_t sas_can_counter(const uint8_t data[SAS_CAN_FRAME_LENGTH])
{
    return (uint8_t)(data[SAS_CAN_COUNTER_BYTE] & SAS_CAN_COUNTER_MASK);
}

/* The verdict on a received frame of one of the protocol's IDs, in the order it is checked. */
enum sas_can_check {
    SAS_CAN_OK = 0,
    SAS_CAN_BAD_LENGTH = 1,     /* not 8 data bytes (data may be NULL then) */
    SAS_CAN_BAD_CRC = 2,        /* data[7] is not sas_can_checksum(id, data) */
};

/* Check a received frame: length first, then the checksum. A frame that fails is ignored as if it had
 * not arrived (it does not feed the watchdog). */
enum sas_can_check sas_can_check(uint16_t id, const uint8_t *data, size_t length);

/* Follows the rolling counter of one received message type (rig/protocol/rolling_counter.py's
 * CounterTracker): a step of 1 (15 -> 0 included) is in order, a step of k > 1 means k - 1 frames were
 * lost, a step of 0 is a duplicate, to be dropped. The first value after a reset is in order. Sixteen or
 * more lost frames in a row cannot be seen in the counter: the receive timeout catches those. */
struct sas_can_counter_tracker {
    bool has_last;
    uint8_t last;
    uint32_t received;          /* values accepted by sas_can_counter_tracker_update() */
    uint32_t missed;            /* total frames lost */
    uint32_t duplicates;        /* total duplicates */
};

/* What one counter value says about the frames before it. */
struct sas_can_counter_step {
    uint8_t missed;             /* frames lost just before this one, 0..14 */
    bool duplicate;             /* repeats the previous value: drop the frame */
};

/* Forget the history (the next value starts a new sequence) and zero the totals. */
void sas_can_counter_tracker_reset(struct sas_can_counter_tracker *tracker);

/* Account for the counter of the next received frame. Returns false, changing nothing (step is set to
 * in order), for a value above 15; true otherwise, with *step filled in. */
bool sas_can_counter_tracker_update(struct sas_can_counter_tracker *tracker, uint8_t counter,
                                    struct sas_can_counter_step *step);

#endif
