/* Native test program of the CAN side: the generated codec (can/sas_rig.c) and can/sas_can.c.
 *
 *   test_can            built-in checks against values from docs/protocol.md; exit 0 when all pass
 *   test_can --stdin    read commands from stdin, answer each with one line on stdout, so that
 *                       tests/firmware/test_can_codec.py can compare with the host's Python codec
 *
 * Commands (numbers decimal or 0x-hex, bytes hex; signal names as in the DBC, values raw integers):
 *   encode SAS_SAMPLE ArmCount=-2 CurrentMeas=-1 Status=18 Counter=15
 *       -> FE FF FF FF FF 12 0F AD      (packed, then sealed with its Counter)
 *       -> ERR OUT_OF_RANGE | ERR UNKNOWN_MESSAGE | ERR UNKNOWN_SIGNAL | ERR BAD_VALUE
 *   decode 0x100 F4 01 01 00 00 00 03 13
 *       -> OK SAS_COMMAND CurrentCmd=500 Enable=1 Counter=3
 *       -> BAD_CRC SAS_COMMAND | BAD_LENGTH SAS_COMMAND | NOT_OURS (not one of the protocol's IDs)
 *   seal 0x210 15 1F FF FF FF FF FF 50 00   -> 1F FF FF FF FF FF 5F B9
 *   checksum 0x100 F4 01 01 00 00 00 03 00  -> 13
 *   crc8 31 32 33 34 35 36 37 38 39         -> 4B
 *   track 14 15 0 3 3 16                    -> steps=0,0,0,2,D,E received=5 missed=2 duplicates=1
 *       (one fresh tracker per line; per value the frames missed, D duplicate, E rejected)
 */
#include <errno.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../can/sas_can.h"
#include "../can/sas_rig.h"

/* ------------------------------------------------------------------------ the messages, as a table */
union any_msg {
    struct sas_rig_sas_command_t command;
    struct sas_rig_sas_heartbeat_t heartbeat;
    struct sas_rig_sas_sample_t sample;
    struct sas_rig_sas_sample_aux_t sample_aux;
    struct sas_rig_sas_status_t status;
};

struct signal_desc {
    const char *name;
    long long type_min, type_max;   /* of the struct field's C type */
    void (*set)(union any_msg *m, long long value);
    long long (*get)(const union any_msg *m);
    bool (*in_range)(long long value);   /* the generated range check (value already fits the type) */
};

struct message_desc {
    const char *name;
    uint16_t id;
    int (*init)(union any_msg *m);
    int (*pack)(uint8_t *data, const union any_msg *m);
    int (*unpack)(union any_msg *m, const uint8_t *data);
    const struct signal_desc *signals;
    size_t signal_count;
    size_t counter_index;            /* which of the signals is the Counter */
};

/* The Checksum signal is left out: sas_can_seal() writes it, sas_can_check() reads it. */
#define COMMAND_SIGNALS(X) \
    X(command, current_cmd, "CurrentCmd", uint16_t, 0, UINT16_MAX) \
    X(command, enable, "Enable", uint8_t, 0, UINT8_MAX) \
    X(command, counter, "Counter", uint8_t, 0, UINT8_MAX)
#define HEARTBEAT_SIGNALS(X) \
    X(heartbeat, counter, "Counter", uint8_t, 0, UINT8_MAX)
#define SAMPLE_SIGNALS(X) \
    X(sample, arm_count, "ArmCount", int32_t, INT32_MIN, INT32_MAX) \
    X(sample, current_meas, "CurrentMeas", int16_t, INT16_MIN, INT16_MAX) \
    X(sample, status, "Status", uint8_t, 0, UINT8_MAX) \
    X(sample, counter, "Counter", uint8_t, 0, UINT8_MAX)
#define SAMPLE_AUX_SIGNALS(X) \
    X(sample_aux, drum_count, "DrumCount", int32_t, INT32_MIN, INT32_MAX) \
    X(sample_aux, device_time, "DeviceTime", uint32_t, 0, UINT32_MAX) \
    X(sample_aux, counter, "Counter", uint8_t, 0, UINT8_MAX)
#define STATUS_SIGNALS(X) \
    X(status, status, "Status", uint8_t, 0, UINT8_MAX) \
    X(status, current_cmd_echo, "CurrentCmdEcho", uint16_t, 0, UINT16_MAX) \
    X(status, encoder_counts_per_rev, "EncoderCountsPerRev", uint16_t, 0, UINT16_MAX) \
    X(status, watchdog_timeout, "WatchdogTimeout", uint8_t, 0, UINT8_MAX) \
    X(status, counter, "Counter", uint8_t, 0, UINT8_MAX) \
    X(status, fault, "Fault", uint8_t, 0, UINT8_MAX)

#define DEFINE_ACCESSORS(msg, field, label, ctype, tmin, tmax) \
    static void set_##msg##_##field(union any_msg *m, long long value) { m->msg.field = (ctype)value; } \
    static long long get_##msg##_##field(const union any_msg *m) { return (long long)m->msg.field; } \
    static bool range_##msg##_##field(long long value) \
    { \
        return sas_rig_sas_##msg##_##field##_is_in_range((ctype)value); \
    }
#define SIGNAL_ENTRY(msg, field, label, ctype, tmin, tmax) \
    {label, (long long)(tmin), (long long)(tmax), set_##msg##_##field, get_##msg##_##field, \
     range_##msg##_##field},
#define DEFINE_MESSAGE(msg) \
    static int init_##msg(union any_msg *m) { return sas_rig_sas_##msg##_init(&m->msg); } \
    static int pack_##msg(uint8_t *data, const union any_msg *m) \
    { \
        return sas_rig_sas_##msg##_pack(data, &m->msg, SAS_CAN_FRAME_LENGTH); \
    } \
    static int unpack_##msg(union any_msg *m, const uint8_t *data) \
    { \
        return sas_rig_sas_##msg##_unpack(&m->msg, data, SAS_CAN_FRAME_LENGTH); \
    }

COMMAND_SIGNALS(DEFINE_ACCESSORS)
HEARTBEAT_SIGNALS(DEFINE_ACCESSORS)
SAMPLE_SIGNALS(DEFINE_ACCESSORS)
SAMPLE_AUX_SIGNALS(DEFINE_ACCESSORS)
STATUS_SIGNALS(DEFINE_ACCESSORS)
DEFINE_MESSAGE(command)
DEFINE_MESSAGE(heartbeat)
DEFINE_MESSAGE(sample)
DEFINE_MESSAGE(sample_aux)
DEFINE_MESSAGE(status)

static const struct signal_desc command_signals[] = {COMMAND_SIGNALS(SIGNAL_ENTRY)};
static const struct signal_desc heartbeat_signals[] = {HEARTBEAT_SIGNALS(SIGNAL_ENTRY)};
static const struct signal_desc sample_signals[] = {SAMPLE_SIGNALS(SIGNAL_ENTRY)};
static const struct signal_desc sample_aux_signals[] = {SAMPLE_AUX_SIGNALS(SIGNAL_ENTRY)};
static const struct signal_desc status_signals[] = {STATUS_SIGNALS(SIGNAL_ENTRY)};

#define COUNT(array) (sizeof(array) / sizeof((array)[0]))
#define MESSAGE_ENTRY(msg, NAME, counter_at) \
    {SAS_RIG_SAS_##NAME##_NAME, SAS_RIG_SAS_##NAME##_FRAME_ID, init_##msg, pack_##msg, unpack_##msg, \
     msg##_signals, COUNT(msg##_signals), counter_at}

static const struct message_desc messages[] = {
    MESSAGE_ENTRY(command, COMMAND, 2u),
    MESSAGE_ENTRY(heartbeat, HEARTBEAT, 0u),
    MESSAGE_ENTRY(sample, SAMPLE, 3u),
    MESSAGE_ENTRY(sample_aux, SAMPLE_AUX, 2u),
    MESSAGE_ENTRY(status, STATUS, 4u),
};

static const struct message_desc *message_by_name(const char *name)
{
    for (size_t i = 0; i < COUNT(messages); i++) {
        if (strcmp(messages[i].name, name) == 0) {
            return &messages[i];
        }
    }
    return NULL;
}

static const struct message_desc *message_by_id(unsigned long id)
{
    for (size_t i = 0; i < COUNT(messages); i++) {
        if (messages[i].id == id) {
            return &messages[i];
        }
    }
    return NULL;
}

static const struct signal_desc *signal_by_name(const struct message_desc *message, const char *name,
                                                size_t length)
{
    for (size_t i = 0; i < message->signal_count; i++) {
        const char *candidate = message->signals[i].name;
        if (strlen(candidate) == length && strncmp(candidate, name, length) == 0) {
            return &message->signals[i];
        }
    }
    return NULL;
}

/* ------------------------------------------------------------------------------------------ parsing */
static bool parse_integer(const char *text, long long *value)
{
    char *end = NULL;
    errno = 0;
    *value = strtoll(text, &end, 0);
    return errno == 0 && end != text && *end == '\0';
}

static bool parse_byte(const char *text, uint8_t *byte)
{
    char *end = NULL;
    errno = 0;
    unsigned long value = strtoul(text, &end, 16);
    if (errno != 0 || end == text || *end != '\0' || value > 0xFFu || text[0] == '-') {
        return false;
    }
    *byte = (uint8_t)value;
    return true;
}

static bool parse_id(const char *text, uint16_t *id)
{
    long long value = 0;
    if (text == NULL || !parse_integer(text, &value) || value < 0 || value > 0x7FF) {
        return false;
    }
    *id = (uint16_t)value;
    return true;
}

#define MAX_BYTES 64u

/* The remaining tokens as bytes; false on a bad token or too many. */
static bool parse_bytes(uint8_t bytes[MAX_BYTES], size_t *count)
{
    *count = 0;
    for (const char *token = strtok(NULL, " \t"); token != NULL; token = strtok(NULL, " \t")) {
        if (*count == MAX_BYTES || !parse_byte(token, &bytes[*count])) {
            return false;
        }
        (*count)++;
    }
    return true;
}

static void print_bytes(const uint8_t *bytes, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        printf(i == 0 ? "%02X" : " %02X", bytes[i]);
    }
    printf("\n");
}

/* ----------------------------------------------------------------------------------------- commands */
static void command_encode(void)
{
    const char *name = strtok(NULL, " \t");
    const struct message_desc *message = name == NULL ? NULL : message_by_name(name);
    if (message == NULL) {
        printf("ERR UNKNOWN_MESSAGE\n");
        return;
    }
    union any_msg msg;
    (void)message->init(&msg);
    for (const char *token = strtok(NULL, " \t"); token != NULL; token = strtok(NULL, " \t")) {
        const char *equals = strchr(token, '=');
        const struct signal_desc *signal =
            equals == NULL ? NULL : signal_by_name(message, token, (size_t)(equals - token));
        long long value = 0;
        if (signal == NULL) {
            printf("ERR UNKNOWN_SIGNAL\n");
            return;
        }
        if (!parse_integer(equals + 1, &value)) {
            printf("ERR BAD_VALUE\n");
            return;
        }
        if (value < signal->type_min || value > signal->type_max || !signal->in_range(value)) {
            printf("ERR OUT_OF_RANGE\n");
            return;
        }
        signal->set(&msg, value);
    }
    uint8_t data[SAS_CAN_FRAME_LENGTH];
    if (message->pack(data, &msg) != (int)SAS_CAN_FRAME_LENGTH) {
        printf("ERR PACK\n");
        return;
    }
    sas_can_seal(message->id, data, (uint8_t)message->signals[message->counter_index].get(&msg));
    print_bytes(data, sizeof data);
}

static void command_decode(void)
{
    uint16_t id = 0;
    uint8_t bytes[MAX_BYTES];
    size_t count = 0;
    if (!parse_id(strtok(NULL, " \t"), &id) || !parse_bytes(bytes, &count)) {
        printf("ERR BAD_VALUE\n");
        return;
    }
    const struct message_desc *message = message_by_id(id);
    if (message == NULL) {
        printf("NOT_OURS\n");
        return;
    }
    switch (sas_can_check(id, bytes, count)) {
    case SAS_CAN_OK:
        break;
    case SAS_CAN_BAD_LENGTH:
        printf("BAD_LENGTH %s\n", message->name);
        return;
    case SAS_CAN_BAD_CRC:
        printf("BAD_CRC %s\n", message->name);
        return;
    default:
        printf("ERR CHECK\n");
        return;
    }
    union any_msg msg;
    if (message->unpack(&msg, bytes) != 0) {
        printf("ERR UNPACK\n");
        return;
    }
    printf("OK %s", message->name);
    for (size_t i = 0; i < message->signal_count; i++) {
        printf(" %s=%lld", message->signals[i].name, message->signals[i].get(&msg));
    }
    printf("\n");
}

static void command_seal(void)
{
    uint16_t id = 0;
    long long counter = 0;
    const char *counter_text = NULL;
    uint8_t bytes[MAX_BYTES];
    size_t count = 0;
    if (!parse_id(strtok(NULL, " \t"), &id) || (counter_text = strtok(NULL, " \t")) == NULL
        || !parse_integer(counter_text, &counter) || counter < 0 || counter > UINT8_MAX
        || !parse_bytes(bytes, &count) || count != SAS_CAN_FRAME_LENGTH) {
        printf("ERR BAD_VALUE\n");
        return;
    }
    sas_can_seal(id, bytes, (uint8_t)counter);
    print_bytes(bytes, count);
}

static void command_checksum(void)
{
    uint16_t id = 0;
    uint8_t bytes[MAX_BYTES];
    size_t count = 0;
    if (!parse_id(strtok(NULL, " \t"), &id) || !parse_bytes(bytes, &count) || count != SAS_CAN_FRAME_LENGTH) {
        printf("ERR BAD_VALUE\n");
        return;
    }
    printf("%02X\n", sas_can_checksum(id, bytes));
}

static void command_crc8(void)
{
    uint8_t bytes[MAX_BYTES];
    size_t count = 0;
    if (!parse_bytes(bytes, &count)) {
        printf("ERR BAD_VALUE\n");
        return;
    }
    printf("%02X\n", sas_can_crc8(bytes, count));
}

static void command_track(void)
{
    struct sas_can_counter_tracker tracker;
    sas_can_counter_tracker_reset(&tracker);
    printf("steps=");
    bool first = true;
    for (const char *token = strtok(NULL, " \t"); token != NULL; token = strtok(NULL, " \t")) {
        long long value = 0;
        struct sas_can_counter_step step;
        bool accepted = parse_integer(token, &value) && value >= 0 && value <= UINT8_MAX
                        && sas_can_counter_tracker_update(&tracker, (uint8_t)value, &step);
        printf(first ? "" : ",");
        first = false;
        if (!accepted) {
            printf("E");
        } else if (step.duplicate) {
            printf("D");
        } else {
            printf("%u", (unsigned)step.missed);
        }
    }
    printf(" received=%lu missed=%lu duplicates=%lu\n", (unsigned long)tracker.received,
           (unsigned long)tracker.missed, (unsigned long)tracker.duplicates);
}

static int run_commands(void)
{
    char line[1024];
    while (fgets(line, sizeof line, stdin) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        const char *command = strtok(line, " \t");
        if (command == NULL || command[0] == '#') {
            continue;
        }
        if (strcmp(command, "encode") == 0) {
            command_encode();
        } else if (strcmp(command, "decode") == 0) {
            command_decode();
        } else if (strcmp(command, "seal") == 0) {
            command_seal();
        } else if (strcmp(command, "checksum") == 0) {
            command_checksum();
        } else if (strcmp(command, "crc8") == 0) {
            command_crc8();
        } else if (strcmp(command, "track") == 0) {
            command_track();
        } else {
            printf("ERR UNKNOWN_COMMAND\n");
        }
    }
    return fflush(stdout) == 0 && !ferror(stdin) ? 0 : 1;
}

/* ------------------------------------------------------------------------------------ built-in checks */
static int failures;
static int checks;

#define CHECK(condition) \
    do { \
        checks++; \
        if (!(condition)) { \
            failures++; \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #condition); \
        } \
    } while (0)

static int self_test(void)
{
    /* CRC-8/SAE-J1850 check value. */
    const uint8_t ascii[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    CHECK(sas_can_crc8(ascii, sizeof ascii) == 0x4Bu);

    /* docs/protocol.md: SAS_COMMAND 0.5 A, enabled, counter 3 is F4 01 01 00 00 00 03 13. */
    const uint8_t example[8] = {0xF4, 0x01, 0x01, 0x00, 0x00, 0x00, 0x03, 0x13};
    struct sas_rig_sas_command_t command;
    uint8_t data[8];
    (void)sas_rig_sas_command_init(&command);
    command.current_cmd = 500u;
    command.enable = 1u;
    CHECK(sas_rig_sas_command_pack(data, &command, sizeof data) == 8);
    sas_can_seal(SAS_RIG_SAS_COMMAND_FRAME_ID, data, 3u);
    CHECK(memcmp(data, example, sizeof data) == 0);
    CHECK(sas_can_check(0x100u, example, 8u) == SAS_CAN_OK);
    CHECK(sas_can_check(0x100u, example, 7u) == SAS_CAN_BAD_LENGTH);
    CHECK(sas_can_check(0x101u, example, 8u) == SAS_CAN_BAD_CRC);
    CHECK(sas_can_counter(example) == 3u);
    for (unsigned bit = 0; bit < 64u; bit++) {
        memcpy(data, example, sizeof data);
        data[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        CHECK(sas_can_check(0x100u, data, 8u) == SAS_CAN_BAD_CRC);
    }
    struct sas_rig_sas_command_t decoded;
    CHECK(sas_rig_sas_command_unpack(&decoded, example, 8u) == 0);
    CHECK(decoded.current_cmd == 500u && decoded.enable == 1u && decoded.counter == 3u);

    /* Sealing keeps SAS_STATUS's Fault in byte 6 bits 4-7 (a hand-worked vector of
     * tests/rig/protocol/test_can_wire_vectors.py: fault 5, counter 15). */
    uint8_t status[8] = {0x1F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x50, 0x00};
    const uint8_t status_sealed[8] = {0x1F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x5F, 0xB9};
    sas_can_seal(SAS_RIG_SAS_STATUS_FRAME_ID, status, 15u);
    CHECK(memcmp(status, status_sealed, sizeof status) == 0);

    /* The counter rule (docs/protocol.md, "Counter"). */
    CHECK(sas_can_counter_next(15u) == 0u && sas_can_counter_next(3u) == 4u);
    struct sas_can_counter_tracker tracker;
    struct sas_can_counter_step step;
    sas_can_counter_tracker_reset(&tracker);
    CHECK(sas_can_counter_tracker_update(&tracker, 14u, &step) && step.missed == 0u && !step.duplicate);
    CHECK(sas_can_counter_tracker_update(&tracker, 15u, &step) && step.missed == 0u && !step.duplicate);
    CHECK(sas_can_counter_tracker_update(&tracker, 0u, &step) && step.missed == 0u && !step.duplicate);
    CHECK(sas_can_counter_tracker_update(&tracker, 3u, &step) && step.missed == 2u && !step.duplicate);
    CHECK(sas_can_counter_tracker_update(&tracker, 3u, &step) && step.missed == 0u && step.duplicate);
    CHECK(!sas_can_counter_tracker_update(&tracker, 16u, &step));
    CHECK(sas_can_counter_tracker_update(&tracker, 2u, &step) && step.missed == 14u && !step.duplicate);
    CHECK(tracker.received == 6u && tracker.missed == 16u && tracker.duplicates == 1u);
    sas_can_counter_tracker_reset(&tracker);
    CHECK(sas_can_counter_tracker_update(&tracker, 9u, &step) && step.missed == 0u && !step.duplicate);
    CHECK(tracker.received == 1u && tracker.missed == 0u && tracker.duplicates == 0u);

    if (failures != 0) {
        fprintf(stderr, "test_can: %d of %d checks failed\n", failures, checks);
        return 1;
    }
    printf("test_can: all %d checks passed\n", checks);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 1) {
        return self_test();
    }
    if (argc == 2 && strcmp(argv[1], "--stdin") == 0) {
        return run_commands();
    }
    fprintf(stderr, "usage: %s [--stdin]\n", argv[0]);
    return 2;
}
