/* The bridge's hardware interface: everything the portable core needs from a board, nothing more.
 *
 * Three boards implement it: the real STM32F4 Nucleo-64 (boards/nucleo_f446), QEMU's STM32F405 with a
 * plant fixture standing in for the rig (boards/qemu_f405), and native for the C unit tests
 * (boards/native). The core calls only these functions; it never touches a register.
 *
 * Safety contract: hal_init() leaves the amplifier disabled at 0 mA. Only the core decides to enable it,
 * through hal_amplifier_set(), and it does so only for a valid COMMAND.
 */
#ifndef SAS_HAL_H
#define SAS_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Clocks, pins, UART (with its receive interrupt), tick timer; amplifier disabled at 0 mA. */
void hal_init(void);

/* The board's microsecond clock, free running, wrapping at 2^32 us (71.6 min). */
uint32_t hal_time_us(void);

/* True once per control tick (1 kHz): the tick timer fired since the last call. Clears the pending tick.
 * *missed receives the ticks that fired while one was already pending (0 normally). */
bool hal_tick_take(uint32_t *missed);

/* Sleep until an interrupt (a tick or a received byte); returns at once when one is pending. */
void hal_idle(void);

/* Encoder counts (hardware counters in encoder mode), signed, zero at power-up unless the board says. */
int32_t hal_arm_count(void);
int32_t hal_drum_count(void);

/* The MR amplifier: the commanded coil current [mA] and the enable line. The core never passes more than
 * its current limit. enable = false must mean 0 A whatever current_ma says. */
void hal_amplifier_set(uint16_t current_ma, bool enable);

/* Measured coil current [mA] (the amplifier's monitor output). */
int16_t hal_current_meas_ma(void);

/* Inputs that force 0 A: the emergency stop (true while pressed) and the amplifier's fault line. */
bool hal_estop_active(void);
bool hal_amplifier_fault(void);

/* UART: non-blocking. read returns the bytes the receive interrupt has buffered (at most max); write queues
 * up to n bytes and returns how many it took (fewer when its buffer is full: the frame is then dropped
 * whole by the core, which checks hal_uart_tx_free() first). */
size_t hal_uart_read(uint8_t *buf, size_t max);
size_t hal_uart_tx_free(void);
size_t hal_uart_write(const uint8_t *buf, size_t n);

/* Bytes the receive interrupt had to drop because its buffer was full (a host that outran the core). */
uint32_t hal_uart_rx_overruns(void);

/* Session events, for the board to show (LED) or, on the emulated board, for the plant fixture: a HELLO
 * puts the arm back at its release angle; the first COMMAND after it releases the arm. */
enum hal_event {
    HAL_EVENT_HELLO = 1,        /* a new host session */
    HAL_EVENT_COMMAND = 2,      /* a valid COMMAND (detail: the current applied, mA) */
    HAL_EVENT_HEARTBEAT = 3,    /* a valid HEARTBEAT */
    HAL_EVENT_OUTPUT_OFF = 4,   /* the core forced 0 A and disabled the output (detail: the fault code) */
    HAL_EVENT_BAD_FRAME = 5,    /* a frame was rejected (detail: the reason, SAS_RX_* in bridge.h) */
};
void hal_event(enum hal_event event, uint32_t detail, uint32_t now_us);

#endif
