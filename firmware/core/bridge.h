/* The rig bridge's state machine: host frames in, samples out, and the safety rules (docs/protocol.md).
 *
 * Pure logic over the hardware interface (hal.h): no registers, no dynamic memory. The rules it owns:
 * - boot and every HELLO: 0 A, output disabled; the first valid COMMAND after them enables the output;
 * - watchdog: armed by that COMMAND; no valid COMMAND or HEARTBEAT for watchdog_timeout_ms -> 0 A, output
 *   off, WATCHDOG_TRIPPED, a FAULT frame; the next valid COMMAND re-enables (a HEARTBEAT does not);
 * - every command is clamped to current_limit_ma (CURRENT_LIMITED while a clamped command is in force);
 * - the emergency stop, the amplifier's fault line and an overcurrent force 0 A with the output off; the
 *   output stays off until a HELLO finds the input clear (a new session, after the operator's check);
 * - a frame with a good CRC but another version, an unknown type or a wrong length is answered with a
 *   FAULT BAD_COMMAND; nothing invalid feeds the watchdog or changes the current.
 */
#ifndef SAS_BRIDGE_H
#define SAS_BRIDGE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "frames.h"
#include "wire_format.h"

typedef struct {
    uint16_t firmware_version;
    uint32_t encoder_counts_per_rev;
    uint32_t drum_counts_per_rev;
    uint16_t current_limit_ma;
    uint16_t overcurrent_ma;
    uint16_t watchdog_timeout_ms;
    uint16_t status_period_ms;
} bridge_config_t;

/* The rig's configuration from rig_config.h. */
bridge_config_t bridge_default_config(void);

typedef struct {
    uint32_t frames_ok;                      /* valid host frames */
    uint32_t rx_errors[SAS_RX_ERROR_COUNT];  /* rejected segments, by reason */
    uint32_t bad_commands;                   /* good-CRC frames refused (answered BAD_COMMAND) */
    uint32_t commands_clamped;               /* COMMANDs above the current limit */
    uint32_t commands_refused;               /* valid COMMANDs while a fault held the output off */
    uint32_t watchdog_trips;
    uint32_t faults;                         /* FAULT frames sent */
    uint32_t tx_dropped;                     /* frames not sent: the UART's buffer was full */
    uint32_t ticks;
    uint32_t ticks_missed;                   /* tick interrupts that found the last one still pending */
} bridge_counters_t;

typedef struct {
    bridge_config_t cfg;
    bridge_counters_t counters;
    sas_receiver_t rx;
    /* session */
    bool armed;              /* a valid COMMAND came since the last HELLO or boot: the watchdog runs */
    bool tripped;            /* the watchdog forced 0 A */
    bool output_enabled;
    bool limited;            /* the command in force was clamped */
    uint16_t applied_ma;     /* what the amplifier is told, after clamping and the safety rules */
    uint32_t last_valid_us;  /* device time of the last valid COMMAND or HEARTBEAT */
    uint16_t fault;          /* the fault reported in STATUS (0: none) */
    uint16_t hold_fault;     /* e-stop, amplifier or overcurrent: output off until a HELLO finds it clear */
    /* what went out last */
    uint16_t sample_seq;     /* SAMPLE frames have their own counter: its gaps count lost samples */
    uint16_t other_seq;      /* every other frame */
    uint16_t status_sent, fault_sent;
    uint32_t status_sent_us;
} bridge_t;

void bridge_init(bridge_t *b, const bridge_config_t *cfg);

/* Bytes from the host (any chunk, cut anywhere); frames are acted on as they complete. */
void bridge_receive(bridge_t *b, const uint8_t *data, size_t n, uint32_t now_us);

/* One control tick: safety inputs, watchdog, then the SAMPLE (stamped now_us) and, when due, a STATUS. */
void bridge_tick(bridge_t *b, uint32_t now_us, uint32_t missed);

/* The status flags the bridge reports now. */
uint16_t bridge_status(const bridge_t *b);

#endif
