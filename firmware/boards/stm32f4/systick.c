/* The 1 kHz control tick from SysTick on the processor clock, and a microsecond clock from it.
 *
 * The tick: the handler marks the tick pending; a tick that fires while one is still pending (the main
 * loop is late) is missed. The handler first asks the board how many periods this interrupt stands for
 * (board_tick()): always 1 on real hardware. On QEMU, whose SysTick interrupts coalesce when the host
 * deschedules the emulator for more than a period, the board's own clock sees more: those periods are
 * emulation artifacts, not the firmware's lateness, so they are handed out late (hal_tick_take returns
 * them one by one, calling board_tick_late() for each) instead of being lost, up to MAX_LATE_TICKS.
 *
 * systick_time_us() = ms counter * 1000 + the microseconds elapsed in the current period (from the
 * counter's value, which counts down from RELOAD). A reload whose interrupt has not run yet (the caller
 * masks interrupts or runs at a priority at or above SysTick's) shows as SysTick pending with the
 * counter back near the top: that millisecond is added here, so the clock stays monotonic as long as the
 * tick is not held off for more than half a period.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "hal.h"
#include "stm32f4.h"
#include "uart.h"

#define TICK_HZ 1000u
#define RELOAD (BOARD_SYSCLK_HZ / TICK_HZ - 1u)
#define CYCLES_PER_US (BOARD_SYSCLK_HZ / 1000000u)
#define MAX_LATE_TICKS 100u /* beyond this (a 100 ms stall of the emulator) the periods are missed */

_Static_assert(RELOAD <= 0xFFFFFFu, "SysTick reload is 24 bits");
_Static_assert(BOARD_SYSCLK_HZ % 1000000u == 0u, "the microsecond clock needs a whole number of MHz");

static volatile uint32_t ms_count;
static volatile uint32_t tick_pending;
static volatile uint32_t tick_missed;
static volatile uint32_t tick_late; /* periods owed after coalesced interrupts (QEMU only) */

void systick_start(void)
{
    SYST_CSR = 0u;
    SYST_RVR = RELOAD;
    SYST_CVR = 0u; /* any write clears the counter: it reloads on the next clock */
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | ((uint32_t)PRIO_BYTE(PRIO_SYSTICK) << 24);
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
}

void SysTick_Handler(void)
{
    ms_count = ms_count + 1u; /* first, so that board_tick() and everything after see the new period */
    uart_rx_poll(&board_host_uart);
    uint32_t periods = board_tick();
    if (periods > 1u) {
        uint32_t extra = periods - 1u;
        ms_count = ms_count + extra;
        uint32_t room = MAX_LATE_TICKS - tick_late;
        if (extra > room) {
            tick_missed = tick_missed + (extra - room);
            extra = room;
        }
        tick_late = tick_late + extra;
    }
    if (tick_pending) {
        tick_missed = tick_missed + 1u;
    } else {
        tick_pending = 1u;
    }
}

uint32_t systick_untaken(void)
{
    return tick_missed;
}

uint32_t systick_time_us(void)
{
    uint32_t ms, val, pending;
    do {
        ms = ms_count;
        val = SYST_CVR;
        pending = SCB_ICSR & SCB_ICSR_PENDSTSET;
    } while (ms != ms_count);
    if (pending && val > RELOAD / 2u) {
        ms += 1u; /* the counter reloaded, its interrupt has not run yet */
    }
    return ms * 1000u + (RELOAD - val) / CYCLES_PER_US;
}

bool hal_tick_take(uint32_t *missed)
{
    uint32_t primask = irq_save();
    bool take = tick_pending != 0u;
    uint32_t m = tick_missed;
    if (take) {
        tick_pending = 0u;
        tick_missed = 0u;
    } else if (tick_late != 0u) {
        tick_late = tick_late - 1u;
        board_tick_late();
        take = true;
        m = 0u;
    }
    irq_restore(primask);
    if (missed != NULL) {
        *missed = take ? m : 0u;
    }
    return take;
}

void hal_idle(void)
{
    /* With interrupts masked, WFI still wakes on a pending interrupt, which then runs at irq_restore:
     * no wake-up can slip in between the check and the sleep. */
    uint32_t primask = irq_save();
    uart_rx_poll(&board_host_uart);
    if (!tick_pending && !tick_late && uart_rx_count(&board_host_uart) == 0u) {
        __asm volatile("dsb\n\twfi" : : : "memory");
    }
    irq_restore(primask);
}
