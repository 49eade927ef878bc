/* Test driver of the portable core on the native board: reads commands on stdin, one per line, and prints
 * what the core did. tests/firmware/test_native_core.py writes the scripts from the host's Python codec and
 * reads the answers back with it, so the C core is checked against the host's own encoder and decoder.
 *
 *   cobs_encode HEX | cobs_decode HEX | crc HEX      -> "= HEX" ("= error" for a bad packet)
 *   encode TYPE SEQ TIME PAYLOAD_HEX                 -> "= WIRE_HEX"
 *   decode SEGMENT_HEX                               -> "= ok TYPE SEQ TIME PAYLOAD_HEX" | "= error REASON TYPE"
 *   init | time US | advance US | tick | ticks N STEP_US
 *   rx HEX                                           (bytes from the host, at the current time)
 *   estop 0|1 | ampfault 0|1 | meas MA | meas follow | arm N | drum N | txcap N | drain | events 0|1
 *   counters | state                                 -> one line of key=value
 * The board prints "tx HEX" for every UART write, "amp MA EN US" for every change of the amplifier output
 * and, with events on, "event KIND DETAIL US". Every line the driver does not understand is "? LINE", so a
 * typo in a test script fails the test instead of being skipped.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bridge.h"
#include "cobs.h"
#include "crc16.h"
#include "frames.h"
#include "hal_native.h"

static bridge_t bridge;

static size_t parse_hex(const char *s, uint8_t *out, size_t max)
{
    size_t n = 0;
    while (s[0] && s[1] && n < max) {
        unsigned v;
        if (sscanf(s, "%2x", &v) != 1) {
            break;
        }
        out[n++] = (uint8_t)v;
        s += 2;
    }
    return n;
}

static void print_hex(const char *prefix, const uint8_t *p, size_t n)
{
    printf("%s", prefix);
    for (size_t i = 0; i < n; i++) {
        printf("%02x", p[i]);
    }
    printf("\n");
}

static const char *arg(const char *line, const char *cmd)
{
    size_t k = strlen(cmd);
    if (strncmp(line, cmd, k) == 0 && (line[k] == ' ' || line[k] == '\0')) {
        return line[k] == ' ' ? line + k + 1 : line + k;
    }
    return NULL;
}

static void print_counters(void)
{
    static const char *names[SAS_RX_ERROR_COUNT] = {"bad_cobs", "bad_crc", "too_short", "bad_version",
                                                    "unknown_type", "bad_length", "oversize", "decode",
                                                    "out_of_range"};
    const bridge_counters_t *c = &bridge.counters;
    printf("counters frames_ok=%lu bad_commands=%lu commands_clamped=%lu commands_refused=%lu "
           "watchdog_trips=%lu faults=%lu tx_dropped=%lu ticks=%lu",
           (unsigned long)c->frames_ok, (unsigned long)c->bad_commands, (unsigned long)c->commands_clamped,
           (unsigned long)c->commands_refused, (unsigned long)c->watchdog_trips, (unsigned long)c->faults,
           (unsigned long)c->tx_dropped, (unsigned long)c->ticks);
    for (int i = 0; i < SAS_RX_ERROR_COUNT; i++) {
        printf(" %s=%lu", names[i], (unsigned long)c->rx_errors[i]);
    }
    printf("\n");
}

static void print_state(void)
{
    printf("state applied=%u enabled=%d tripped=%d armed=%d fault=%u hold=%u status=%u\n",
           (unsigned)bridge.applied_ma, bridge.output_enabled, bridge.tripped, bridge.armed,
           (unsigned)bridge.fault, (unsigned)bridge.hold_fault, (unsigned)bridge_status(&bridge));
}

static void reset_bridge(void)
{
    bridge_config_t cfg = bridge_default_config();
    bridge_init(&bridge, &cfg);
}

int main(void)
{
    static char line[1 << 21]; /* an rx line may carry 1 MB of hex in a few chunks */
    static uint8_t bytes[1 << 20];
    setvbuf(stdout, NULL, _IOFBF, 1 << 16);
    hal_init();
    reset_bridge();
    while (fgets(line, sizeof line, stdin)) {
        line[strcspn(line, "\r\n")] = '\0';
        const char *a;
        if (line[0] == '\0' || line[0] == '#') {
            continue;
        } else if ((a = arg(line, "cobs_encode"))) {
            size_t n = parse_hex(a, bytes, sizeof bytes / 2);
            static uint8_t out[(1 << 19) + 4096];
            print_hex("= ", out, sas_cobs_encode(bytes, n, out));
        } else if ((a = arg(line, "cobs_decode"))) {
            size_t n = parse_hex(a, bytes, sizeof bytes / 2), m;
            static uint8_t out[1 << 19];
            if (sas_cobs_decode(bytes, n, out, sizeof out, &m)) {
                print_hex("= ", out, m);
            } else {
                printf("= error\n");
            }
        } else if ((a = arg(line, "crc"))) {
            size_t n = parse_hex(a, bytes, sizeof bytes);
            printf("= %04x\n", sas_crc16(bytes, n));
        } else if ((a = arg(line, "encode"))) {
            unsigned type, seq;
            unsigned long t;
            char hex[256] = "";
            if (sscanf(a, "%u %u %lu %255s", &type, &seq, &t, hex) < 3) {
                printf("? %s\n", line);
                continue;
            }
            if (strcmp(hex, "-") == 0) {
                hex[0] = '\0';
            }
            uint8_t payload[SAS_MAX_PAYLOAD_BYTES];
            size_t n = parse_hex(hex, payload, sizeof payload);
            uint8_t wire[SAS_MAX_WIRE_BYTES];
            print_hex("= ", wire, sas_frame_encode((uint8_t)type, (uint16_t)seq, (uint32_t)t, payload, n, wire));
        } else if ((a = arg(line, "decode"))) {
            size_t n = parse_hex(a, bytes, sizeof bytes);
            sas_frame_t f;
            enum sas_rx_error why;
            uint8_t type_byte = 0;
            if (sas_frame_decode(bytes, n, &f, &why, &type_byte)) {
                printf("= ok %u %u %lu ", f.type, f.seq, (unsigned long)f.device_time_us);
                print_hex("", f.payload, f.payload_len);
            } else {
                printf("= error %d %u\n", (int)why, type_byte);
            }
        } else if (arg(line, "init")) {
            reset_bridge();
        } else if ((a = arg(line, "time"))) {
            native.now_us = (uint32_t)strtoul(a, NULL, 10);
        } else if ((a = arg(line, "advance"))) {
            native.now_us += (uint32_t)strtoul(a, NULL, 10);
        } else if (arg(line, "tick")) {
            bridge_tick(&bridge, native.now_us, 0);
        } else if ((a = arg(line, "ticks"))) {
            unsigned long count, step;
            if (sscanf(a, "%lu %lu", &count, &step) != 2) {
                printf("? %s\n", line);
                continue;
            }
            for (unsigned long k = 0; k < count; k++) {
                native.now_us += (uint32_t)step;
                bridge_tick(&bridge, native.now_us, 0);
            }
        } else if ((a = arg(line, "rx"))) {
            size_t n = parse_hex(a, bytes, sizeof bytes);
            bridge_receive(&bridge, bytes, n, native.now_us);
        } else if ((a = arg(line, "estop"))) {
            native.estop = atoi(a) != 0;
        } else if ((a = arg(line, "ampfault"))) {
            native.amp_fault = atoi(a) != 0;
        } else if ((a = arg(line, "meas"))) {
            native.meas_follows = strcmp(a, "follow") == 0;
            native.meas_ma = (int16_t)atoi(a);
        } else if ((a = arg(line, "arm"))) {
            native.arm_count = (int32_t)strtol(a, NULL, 10);
        } else if ((a = arg(line, "drum"))) {
            native.drum_count = (int32_t)strtol(a, NULL, 10);
        } else if ((a = arg(line, "txcap"))) {
            native.tx_capacity = (size_t)strtoul(a, NULL, 10);
        } else if (arg(line, "drain")) {
            native.tx_used = 0;
        } else if ((a = arg(line, "events"))) {
            native.log_events = atoi(a) != 0;
        } else if (arg(line, "counters")) {
            print_counters();
        } else if (arg(line, "state")) {
            print_state();
        } else {
            printf("? %s\n", line);
        }
    }
    return 0;
}
