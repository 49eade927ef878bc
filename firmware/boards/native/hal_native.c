/* The native board: hal.h on the host, for the C unit tests. Inputs are set by the test driver, outputs
 * are recorded (and printed by tests/test_core.c) so that a test reads what a board would have done. */
#include "hal_native.h"

#include <stdio.h>

struct native_board native = {.tx_capacity = (size_t)1 << 30}; /* unlimited unless a test sets txcap */

void hal_init(void) { hal_amplifier_set(0, false); }
uint32_t hal_time_us(void) { return native.now_us; }

bool hal_tick_take(uint32_t *missed)
{
    *missed = 0;
    return false; /* the driver calls bridge_tick itself */
}

void hal_idle(void) {}
int32_t hal_arm_count(void) { return native.arm_count; }
int32_t hal_drum_count(void) { return native.drum_count; }

void hal_amplifier_set(uint16_t current_ma, bool enable)
{
    if (native.amp_ma != current_ma || native.amp_enabled != enable || !native.amp_known) {
        printf("amp %u %d %lu\n", (unsigned)current_ma, enable ? 1 : 0, (unsigned long)native.now_us);
    }
    native.amp_known = true;
    native.amp_ma = current_ma;
    native.amp_enabled = enable;
}

int16_t hal_current_meas_ma(void) { return native.meas_follows ? (int16_t)(native.amp_enabled ? native.amp_ma : 0) : native.meas_ma; }
bool hal_estop_active(void) { return native.estop; }
bool hal_amplifier_fault(void) { return native.amp_fault; }

size_t hal_uart_read(uint8_t *buf, size_t max)
{
    (void)buf;
    (void)max;
    return 0;
}

size_t hal_uart_tx_free(void) { return native.tx_capacity > native.tx_used ? native.tx_capacity - native.tx_used : 0; }

size_t hal_uart_write(const uint8_t *buf, size_t n)
{
    size_t room = hal_uart_tx_free();
    if (n > room) {
        n = room;
    }
    printf("tx ");
    for (size_t i = 0; i < n; i++) {
        printf("%02x", buf[i]);
    }
    printf("\n");
    native.tx_used += n;
    return n;
}

uint32_t hal_uart_rx_overruns(void) { return 0; }

void hal_event(enum hal_event event, uint32_t detail, uint32_t now_us)
{
    if (native.log_events) {
        printf("event %d %lu %lu\n", (int)event, (unsigned long)detail, (unsigned long)now_us);
    }
}
