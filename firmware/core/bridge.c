#include "bridge.h"

#include "hal.h"
#include "rig_config.h"

bridge_config_t bridge_default_config(void)
{
    bridge_config_t cfg = {
        .firmware_version = SAS_FIRMWARE_VERSION,
        .encoder_counts_per_rev = SAS_ENCODER_COUNTS_PER_REV,
        .drum_counts_per_rev = SAS_DRUM_COUNTS_PER_REV,
        .current_limit_ma = SAS_CURRENT_LIMIT_MA,
        .overcurrent_ma = SAS_OVERCURRENT_MA,
        .watchdog_timeout_ms = SAS_WATCHDOG_TIMEOUT_MS,
        .status_period_ms = SAS_STATUS_PERIOD_MS,
    };
    return cfg;
}

/* ------------------------------------------------------------------ output */

/* Sends one frame whole or not at all: a frame cut by a full buffer would cost the host two. */
static void send(bridge_t *b, uint8_t type, uint16_t seq, uint32_t now_us, const uint8_t *payload, size_t len)
{
    uint8_t wire[SAS_MAX_WIRE_BYTES];
    size_t n = sas_frame_encode(type, seq, now_us, payload, len, wire);
    if (hal_uart_tx_free() < n) {
        b->counters.tx_dropped++;
        return;
    }
    hal_uart_write(wire, n);
}

static void send_other(bridge_t *b, uint8_t type, uint32_t now_us, const uint8_t *payload, size_t len)
{
    b->other_seq++;
    send(b, type, b->other_seq, now_us, payload, len);
}

uint16_t bridge_status(const bridge_t *b)
{
    uint16_t s = 0;
    if (b->tripped) {
        s |= SAS_STATUS_WATCHDOG_TRIPPED;
    }
    if (b->limited && b->output_enabled) {
        s |= SAS_STATUS_CURRENT_LIMITED;
    }
    if (b->hold_fault == SAS_FAULT_CODE_AMPLIFIER || b->hold_fault == SAS_FAULT_CODE_EMERGENCY_STOP ||
        b->hold_fault == SAS_FAULT_CODE_OVERCURRENT) {
        s |= SAS_STATUS_AMPLIFIER_FAULT; /* the amplifier is held off: a host must stop its run */
    }
    if (b->output_enabled) {
        s |= SAS_STATUS_OUTPUT_ENABLED;
    }
    return s;
}

static void send_status(bridge_t *b, uint32_t now_us)
{
    sas_status_t st = {.status = bridge_status(b), .fault = b->fault, .current_cmd_ma = b->applied_ma};
    uint8_t payload[SAS_STATUS_PAYLOAD_BYTES];
    sas_status_pack(&st, payload);
    send_other(b, SAS_TYPE_STATUS, now_us, payload, sizeof payload);
    b->status_sent = st.status;
    b->fault_sent = st.fault;
    b->status_sent_us = now_us;
}

static void send_fault(bridge_t *b, uint16_t code, uint32_t detail, uint32_t now_us)
{
    sas_fault_t f = {.fault = code, .detail = detail};
    uint8_t payload[SAS_FAULT_PAYLOAD_BYTES];
    sas_fault_pack(&f, payload);
    b->counters.faults++;
    send_other(b, SAS_TYPE_FAULT, now_us, payload, sizeof payload);
}

/* 0 A with the output disabled: the one way the core turns the amplifier off. */
static void output_off(bridge_t *b, uint16_t reason, uint32_t now_us)
{
    bool was_on = b->output_enabled || b->applied_ma != 0;
    b->output_enabled = false;
    b->applied_ma = 0;
    b->limited = false;
    hal_amplifier_set(0, false);
    if (was_on) {
        hal_event(HAL_EVENT_OUTPUT_OFF, reason, now_us);
    }
}

/* ------------------------------------------------------------------ host frames */

static void on_hello(bridge_t *b, uint32_t now_us)
{
    /* A new session starts from 0 A with the output off, the watchdog disarmed. A held fault whose input
     * has cleared is let go: the operator has looked at the rig before starting a new session. */
    output_off(b, SAS_FAULT_CODE_NONE, now_us);
    b->armed = false;
    b->tripped = false;
    if (b->hold_fault == SAS_FAULT_CODE_OVERCURRENT ||
        (b->hold_fault == SAS_FAULT_CODE_EMERGENCY_STOP && !hal_estop_active()) ||
        (b->hold_fault == SAS_FAULT_CODE_AMPLIFIER && !hal_amplifier_fault())) {
        b->hold_fault = SAS_FAULT_CODE_NONE;
    }
    b->fault = b->hold_fault;
    hal_event(HAL_EVENT_HELLO, 0, now_us);

    sas_hello_reply_t r = {
        .protocol_version = SAS_PROTOCOL_VERSION,
        .firmware_version = b->cfg.firmware_version,
        .encoder_counts_per_rev = b->cfg.encoder_counts_per_rev,
        .drum_counts_per_rev = b->cfg.drum_counts_per_rev,
        .current_limit_ma = b->cfg.current_limit_ma,
        .watchdog_timeout_ms = b->cfg.watchdog_timeout_ms,
    };
    uint8_t payload[SAS_HELLO_REPLY_PAYLOAD_BYTES];
    sas_hello_reply_pack(&r, payload);
    send_other(b, SAS_TYPE_HELLO_REPLY, now_us, payload, sizeof payload);
    send_status(b, now_us);
}

static void on_command(bridge_t *b, const sas_frame_t *f, uint32_t now_us)
{
    sas_command_t c;
    sas_command_unpack(f->payload, &c);
    b->last_valid_us = now_us;
    b->armed = true;
    if (b->hold_fault != SAS_FAULT_CODE_NONE) {
        b->counters.commands_refused++; /* valid, so it feeds the watchdog, but the output stays off */
        hal_event(HAL_EVENT_COMMAND, 0, now_us);
        return;
    }
    uint16_t ma = c.current_cmd_ma;
    b->limited = ma > b->cfg.current_limit_ma;
    if (b->limited) {
        ma = b->cfg.current_limit_ma;
        b->counters.commands_clamped++;
    }
    b->tripped = false;
    if (b->fault == SAS_FAULT_CODE_WATCHDOG || b->fault == SAS_FAULT_CODE_BAD_COMMAND) {
        b->fault = SAS_FAULT_CODE_NONE;
    }
    b->output_enabled = true;
    b->applied_ma = ma;
    hal_amplifier_set(ma, true);
    hal_event(HAL_EVENT_COMMAND, ma, now_us);
}

static void on_heartbeat(bridge_t *b, uint32_t now_us)
{
    b->last_valid_us = now_us; /* keeps the command in force; does not re-enable a tripped output */
    hal_event(HAL_EVENT_HEARTBEAT, 0, now_us);
}

static void on_rejected(bridge_t *b, enum sas_rx_error why, uint8_t type_byte, uint32_t now_us)
{
    b->counters.rx_errors[why]++;
    hal_event(HAL_EVENT_BAD_FRAME, (uint32_t)why, now_us);
    if (why == SAS_RX_BAD_VERSION || why == SAS_RX_UNKNOWN_TYPE || why == SAS_RX_BAD_LENGTH) {
        /* a good CRC: a host that means something this bridge does not speak; say so */
        b->counters.bad_commands++;
        if (b->hold_fault == SAS_FAULT_CODE_NONE && !b->tripped) {
            b->fault = SAS_FAULT_CODE_BAD_COMMAND;
        }
        send_fault(b, SAS_FAULT_CODE_BAD_COMMAND, type_byte, now_us);
    }
}

static void on_segment(bridge_t *b, const uint8_t *segment, size_t n, uint32_t now_us)
{
    sas_frame_t f;
    enum sas_rx_error why;
    uint8_t type_byte = 0;
    if (!sas_frame_decode(segment, n, &f, &why, &type_byte)) {
        on_rejected(b, why, type_byte, now_us);
        return;
    }
    switch (f.type) {
    case SAS_TYPE_HELLO: on_hello(b, now_us); break;
    case SAS_TYPE_COMMAND: on_command(b, &f, now_us); break;
    case SAS_TYPE_HEARTBEAT: on_heartbeat(b, now_us); break;
    default: /* a bridge-to-host type sent to the bridge: not a frame the bridge takes */
        on_rejected(b, SAS_RX_UNKNOWN_TYPE, f.type, now_us);
        return;
    }
    b->counters.frames_ok++;
}

void bridge_receive(bridge_t *b, const uint8_t *data, size_t n, uint32_t now_us)
{
    for (size_t i = 0; i < n; i++) {
        switch (sas_receiver_push(&b->rx, data[i])) {
        case SAS_RX_SEGMENT:
            on_segment(b, b->rx.buf, b->rx.len, now_us);
            sas_receiver_done(&b->rx);
            break;
        case SAS_RX_OVERFLOW:
            on_rejected(b, SAS_RX_OVERSIZE, 0, now_us);
            break;
        case SAS_RX_NONE:
            break;
        }
    }
}

/* ------------------------------------------------------------------ the tick */

/* A fault that forces the output off until a HELLO finds its input clear. */
static void hold(bridge_t *b, uint16_t code, uint32_t detail, uint32_t now_us)
{
    if (b->hold_fault == code) {
        return;
    }
    b->hold_fault = code;
    b->fault = code;
    output_off(b, code, now_us);
    send_fault(b, code, detail, now_us);
}

void bridge_tick(bridge_t *b, uint32_t now_us, uint32_t missed)
{
    b->counters.ticks++;
    b->counters.ticks_missed += missed;

    /* Safety inputs first: a stop must not wait for the sample to go out. */
    int16_t meas_ma = hal_current_meas_ma();
    if (hal_estop_active()) {
        hold(b, SAS_FAULT_CODE_EMERGENCY_STOP, 0, now_us);
    } else if (hal_amplifier_fault()) {
        hold(b, SAS_FAULT_CODE_AMPLIFIER, 0, now_us);
    } else if (meas_ma > (int32_t)b->cfg.overcurrent_ma || meas_ma < -(int32_t)b->cfg.overcurrent_ma) {
        hold(b, SAS_FAULT_CODE_OVERCURRENT, (uint32_t)(meas_ma < 0 ? -meas_ma : meas_ma), now_us);
    }
    uint32_t silent_us = now_us - b->last_valid_us; /* wraps correctly */
    if (b->armed && !b->tripped && silent_us > (uint32_t)b->cfg.watchdog_timeout_ms * 1000u) {
        b->tripped = true;
        b->counters.watchdog_trips++;
        output_off(b, SAS_FAULT_CODE_WATCHDOG, now_us);
        if (b->hold_fault == SAS_FAULT_CODE_NONE) {
            b->fault = SAS_FAULT_CODE_WATCHDOG;
        }
        send_fault(b, SAS_FAULT_CODE_WATCHDOG, silent_us / 1000u, now_us);
    }

    sas_sample_t s = {
        .arm_count = hal_arm_count(),
        .drum_count = hal_drum_count(),
        .current_meas_ma = meas_ma,
        .status = bridge_status(b),
    };
    uint8_t payload[SAS_SAMPLE_PAYLOAD_BYTES];
    sas_sample_pack(&s, payload);
    b->sample_seq++;
    send(b, SAS_TYPE_SAMPLE, b->sample_seq, now_us, payload, sizeof payload);

    bool changed = s.status != b->status_sent || b->fault != b->fault_sent;
    if (changed || now_us - b->status_sent_us >= (uint32_t)b->cfg.status_period_ms * 1000u) {
        send_status(b, now_us);
    }
}

void bridge_init(bridge_t *b, const bridge_config_t *cfg)
{
    /* everything zero: no session, 0 A, output off */
    uint8_t *p = (uint8_t *)b;
    for (size_t i = 0; i < sizeof *b; i++) {
        p[i] = 0;
    }
    b->cfg = *cfg;
    sas_receiver_init(&b->rx);
    hal_amplifier_set(0, false);
}
