/* HAL of the emulated board: QEMU 7.2's netduinoplus2 machine (STM32F405RG, Cortex-M4F at 168 MHz).
 *
 * What QEMU 7.2 models and what this relies on: the USARTs (stm32f2xx_usart: SR/DR/CR1 and the RXNE
 * interrupt; transmission is instant and TXE always reads 1), SysTick on the 168 MHz CPU
 * clock, TIM2 (stm32f2xx_timer, clocked at 1 GHz in the model), the NVIC. RCC, GPIO and the flash
 * interface are unimplemented (reads 0, writes ignored): no clock or pin setup, and never a wait on a
 * ready bit. No encoders, DAC or ADC for the rig: the plant fixture stands in for the rig.
 *
 * Time: QEMU's timers follow the host clock, but when the host deschedules the emulator for more than a
 * millisecond, SysTick expiries pile up and their interrupts coalesce into one: a clock counting SysTick
 * interrupts fell 1 % to 30 % behind the wall clock on a loaded machine. So hal_time_us() is TIM2, free
 * running at 1 MHz (prescaler 1000 on the model's 1 GHz), which wraps at 2^32 us as the HAL asks and
 * stays on the wall clock, and the SysTick handler counts the periods TIM2 saw since the last interrupt.
 * The extra ones (0.1 % to 1 % of the ticks on an idle machine here) are what the emulated hardware
 * would have delivered: hal_tick_take hands them out late, one by one (systick.c), and the plant steps
 * once per tick handed out, so tick k of a session still sees the plant after k steps.
 *
 *   serial0 = USART1: the bridge's host link (interrupt-driven ring buffers, see uart.h)
 *   serial1 = USART2: the plant fixture's control port, text lines:
 *     in:  "estop 1" / "estop 0" (hal_estop_active), "ampfault 1" / "ampfault 0" (hal_amplifier_fault),
 *          "hlog 0" / "hlog 1" (the H lines off / on; off at reset);
 *          each is acknowledged with "I <t_us> <name> <0|1>", anything else with "I <t_us> ?"
 *     out, as things happen, stamped with the device clock:
 *          A <t_us> <current_ma> <enable>  every change of hal_amplifier_set's arguments
 *          H <t_us>                        every valid COMMAND or HEARTBEAT (hal_event)
 *          E <t_us> <event> <detail>       every other hal_event (the enum hal_event number)
 *          R <t_us>                        the arm released (the first COMMAND after a hold)
 *          P <t_us>                        the arm put back at 5 deg and held (every HELLO)
 *          D <t_us> <lines>                lines dropped so far because the port's buffer was full
 *          F <exception>                   a fault handler ran (the firmware stopped)
 *     The lines carry the core's time (the now_us of hal_event): an A line is written with the hal_event
 *     that follows the change (the core always reports one: the COMMAND that set the current, the
 *     OUTPUT_OFF that cleared it), so an A line and its H or E line have the same time stamp; a change
 *     with no event within 2 ticks is written with the hal_time_us() of the change; D, I and F lines
 *     carry hal_time_us().
 *     Lines are queued whole or dropped (D), never waited for, but QEMU writes each byte synchronously:
 *     a host that opens this port must keep reading it, or the emulated CPU stops when the pty's buffer
 *     is full (about 2000 lines); a port nobody opened just loses its output. Every byte out of an
 *     emulated USART costs the emulator about 10 us: with the H lines (12 bytes a command) a 1 kHz
 *     session fell 0.1 s behind the host in 2.2 s, without them it kept up, so they are off until a test
 *     that needs them says "hlog 1".
 *
 * The plant (plant.c) advances one 1 ms RK4 step per SysTick (before the tick is marked pending) and one
 * per late tick handed out, with the current last given to hal_amplifier_set (0 when disabled), but only
 * once released: like the Python emulator the arm is held at rest at 5 deg until the host's first
 * COMMAND, and every HELLO holds it again. The drum count is 0.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "hal.h"
#include "plant.h"
#include "stm32f4.h"
#include "uart.h"

#define BAUD 921600u /* QEMU ignores the baud rate; set as on the real board */
#define PCLK2_HZ 84000000u
#define PCLK1_HZ 42000000u
#define TIM2_MODEL_HZ 1000000000u /* QEMU 7.2's stm32f405 gives its timers a 1 GHz clock (measured) */

struct uart board_host_uart; /* USART1 */
static struct uart fixture_uart; /* USART2 */

/* The plant: owned by the SysTick handler, reset and released from the main loop with interrupts masked. */
static struct plant plant;
static volatile bool plant_released;
static volatile int32_t arm_count;

static volatile uint16_t amp_current_ma;
static volatile bool amp_enabled;
static volatile bool estop_active;
static volatile bool amp_fault;
static volatile bool h_lines = false; /* the H lines, off until "hlog 1": 1000 lines/s slow QEMU down */
static volatile uint32_t fixture_dropped;
static uint32_t fixture_dropped_reported;

/* ---- fixture output lines ---------------------------------------------------------------------- */
struct line {
    char buf[48];
    size_t len;
};

static void put_char(struct line *l, char c)
{
    if (l->len < sizeof l->buf) {
        l->buf[l->len++] = c;
    }
}

static void put_str(struct line *l, const char *s)
{
    while (*s) {
        put_char(l, *s++);
    }
}

static void put_u32(struct line *l, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    put_char(l, ' ');
    while (n) {
        put_char(l, digits[--n]);
    }
}

static struct line line_start(char kind, uint32_t t_us)
{
    struct line l = {.len = 0};
    put_char(&l, kind);
    put_u32(&l, t_us);
    return l;
}

/* Queue a whole line or drop it (never wait for the port); any context. */
static void fixture_send(struct line *l)
{
    put_char(l, '\n');
    uint32_t primask = irq_save();
    if (fixture_dropped != fixture_dropped_reported) {
        struct line d = line_start('D', hal_time_us());
        put_u32(&d, fixture_dropped);
        put_char(&d, '\n');
        if (uart_tx_free(&fixture_uart) >= d.len + l->len) {
            (void)uart_write(&fixture_uart, (const uint8_t *)d.buf, d.len);
            fixture_dropped_reported = fixture_dropped;
        }
    }
    if (uart_tx_free(&fixture_uart) >= l->len) {
        (void)uart_write(&fixture_uart, (const uint8_t *)l->buf, l->len);
    } else {
        fixture_dropped = fixture_dropped + 1u;
    }
    irq_restore(primask);
}

static void fixture_mark(char kind, uint32_t t_us)
{
    struct line l = line_start(kind, t_us);
    fixture_send(&l);
}

/* ---- fixture input lines (USART2 interrupt) ---------------------------------------------------- */
static char rx_line[32];
static size_t rx_len;
static bool rx_too_long;

static bool line_is(const char *a, const char *b)
{
    while (*a && *a == *b) {
        a++;
        b++;
    }
    return *a == '\0' && *b == '\0';
}

static void fixture_command(const char *cmd)
{
    static const struct {
        const char *text;
        volatile bool *flag;
        bool value;
        const char *name;
    } table[] = {
        {"estop 1", &estop_active, true, "estop"},   {"estop 0", &estop_active, false, "estop"},
        {"ampfault 1", &amp_fault, true, "ampfault"}, {"ampfault 0", &amp_fault, false, "ampfault"},
        {"hlog 1", &h_lines, true, "hlog"},           {"hlog 0", &h_lines, false, "hlog"},
    };
    struct line l = line_start('I', hal_time_us());
    for (size_t k = 0; k < sizeof table / sizeof table[0]; k++) {
        if (line_is(cmd, table[k].text)) {
            *table[k].flag = table[k].value;
            put_char(&l, ' ');
            put_str(&l, table[k].name);
            put_u32(&l, table[k].value ? 1u : 0u);
            fixture_send(&l);
            return;
        }
    }
    put_str(&l, " ?");
    fixture_send(&l);
}

void USART2_IRQHandler(void)
{
    uart_isr(&fixture_uart);
    uint8_t c;
    while (uart_read(&fixture_uart, &c, 1u)) {
        if (c == '\n' || c == '\r') {
            if (rx_len > 0u && !rx_too_long) {
                rx_line[rx_len] = '\0';
                fixture_command(rx_line);
            }
            rx_len = 0u;
            rx_too_long = false;
        } else if (rx_len < sizeof rx_line - 1u) {
            rx_line[rx_len++] = (char)c;
        } else {
            rx_too_long = true;
        }
    }
}

void USART1_IRQHandler(void)
{
    uart_isr(&board_host_uart);
}

/* ---- board hooks ------------------------------------------------------------------------------- */
static uint32_t tick_boundary_us; /* TIM2 time of the last SysTick period accounted for */

/* The A line of the last amplifier change, until the hal_event that follows it gives it its time. */
static struct {
    bool pending;
    uint8_t ticks;
    uint16_t current_ma;
    bool enable;
    uint32_t t_us; /* hal_time_us() at the change: used when no event follows */
} amp_line;

/* Interrupts masked. */
static void amp_line_flush(uint32_t t_us)
{
    if (amp_line.pending) {
        amp_line.pending = false;
        struct line l = line_start('A', t_us);
        put_u32(&l, amp_line.current_ma);
        put_u32(&l, amp_line.enable ? 1u : 0u);
        fixture_send(&l);
    }
}

static void plant_tick(void)
{
    if (plant_released) {
        plant_step(&plant, amp_enabled ? (double)amp_current_ma / 1000.0 : 0.0);
        arm_count = plant_count(&plant);
    }
}

uint32_t board_tick(void)
{
    /* Periods since the last accounted boundary: 1 normally (the interrupt comes a little after the
     * reload); 2 or more when interrupts coalesced. Never 0: the interrupt proves a reload. */
    int32_t since = (int32_t)(TIM_CNT(TIM2_BASE) - tick_boundary_us);
    uint32_t periods = since >= 2000 ? (uint32_t)since / 1000u : 1u;
    tick_boundary_us += periods * 1000u;
    uart_rx_poll(&fixture_uart);
    if (amp_line.pending && ++amp_line.ticks >= 2u) {
        amp_line_flush(amp_line.t_us);
    }
    plant_tick(); /* the extra periods step it in board_tick_late() */
    return periods;
}

void board_tick_late(void)
{
    plant_tick();
}

void board_fault(void)
{
    /* Straight to the fixture port's data register: the interrupts and buffers may be what failed. */
    uint32_t ipsr;
    __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
    struct line l = {.len = 0};
    put_char(&l, 'F');
    put_u32(&l, ipsr & 0x1FFu);
    put_char(&l, '\n');
    for (size_t k = 0; k < l.len; k++) {
        while (!(USART_SR(USART2_BASE) & USART_SR_TXE)) {
        }
        USART_DR(USART2_BASE) = (uint8_t)l.buf[k];
    }
    amp_enabled = false;
    amp_current_ma = 0u;
}

/* ---- HAL --------------------------------------------------------------------------------------- */
static void plant_hold(void)
{
    uint32_t primask = irq_save();
    plant_reset(&plant);
    plant_released = false;
    arm_count = plant_count(&plant);
    irq_restore(primask);
}

void hal_init(void)
{
    amp_enabled = false;
    amp_current_ma = 0u;
    estop_active = false;
    amp_fault = false;
    /* The RCC enables are no-ops in QEMU (no RCC model) but keep the order of the real board. */
    RCC_APB2ENR |= RCC_APB2ENR_USART1EN;
    RCC_APB1ENR |= RCC_APB1ENR_USART2EN;
    RCC_APB1ENR |= RCC_APB1ENR_TIM2EN;
    plant_hold();
    uart_init(&board_host_uart, USART1_BASE, USART_BRR_VALUE(PCLK2_HZ, BAUD));
    uart_init(&fixture_uart, USART2_BASE, USART_BRR_VALUE(PCLK1_HZ, BAUD));
    nvic_enable(IRQ_USART1, PRIO_HOST_UART);
    nvic_enable(IRQ_USART2, PRIO_LOW);
    /* TIM2: the microsecond clock, started with SysTick so that their periods line up. */
    TIM_CR1(TIM2_BASE) = 0u;
    TIM_PSC(TIM2_BASE) = TIM2_MODEL_HZ / 1000000u - 1u;
    TIM_ARR(TIM2_BASE) = 0xFFFFFFFFu;
    TIM_EGR(TIM2_BASE) = TIM_EGR_UG; /* loads the prescaler, counter to 0 */
    TIM_CR1(TIM2_BASE) = TIM_CR1_CEN;
    tick_boundary_us = TIM_CNT(TIM2_BASE);
    systick_start();
}

uint32_t hal_time_us(void)
{
    return TIM_CNT(TIM2_BASE);
}

int32_t hal_arm_count(void)
{
    return arm_count;
}

int32_t hal_drum_count(void)
{
    return 0;
}

void hal_amplifier_set(uint16_t current_ma, bool enable)
{
    if (current_ma == amp_current_ma && enable == amp_enabled) {
        return;
    }
    uint32_t primask = irq_save();
    amp_line_flush(amp_line.t_us); /* a change nobody reported yet: with its own time */
    amp_current_ma = current_ma;
    amp_enabled = enable;
    amp_line.pending = true;
    amp_line.ticks = 0u;
    amp_line.current_ma = current_ma;
    amp_line.enable = enable;
    amp_line.t_us = hal_time_us();
    irq_restore(primask);
}

int16_t hal_current_meas_ma(void)
{
    uint16_t ma = amp_enabled ? amp_current_ma : 0u;
    return (int16_t)(ma > INT16_MAX ? INT16_MAX : ma);
}

bool hal_estop_active(void)
{
    return estop_active;
}

bool hal_amplifier_fault(void)
{
    return amp_fault;
}

void hal_event(enum hal_event event, uint32_t detail, uint32_t now_us)
{
    uint32_t primask = irq_save();
    amp_line_flush(now_us);
    irq_restore(primask);
    switch (event) {
    case HAL_EVENT_COMMAND:
        if (h_lines) {
            fixture_mark('H', now_us);
        }
        if (!plant_released) {
            plant_released = true;
            fixture_mark('R', now_us);
        }
        break;
    case HAL_EVENT_HEARTBEAT:
        if (h_lines) {
            fixture_mark('H', now_us);
        }
        break;
    default: {
        struct line l = line_start('E', now_us);
        put_u32(&l, (uint32_t)event);
        put_u32(&l, detail);
        fixture_send(&l);
        if (event == HAL_EVENT_HELLO) {
            plant_hold();
            fixture_mark('P', now_us);
        }
        break;
    }
    }
}
