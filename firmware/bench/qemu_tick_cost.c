/* Counts the instructions of the bridge's tick work in QEMU (benchmarks/firmware_tick.py runs it).
 *
 * Built instead of core/main.c for the emulated board (make -C firmware qemu-bench). A host session is
 * played in memory: one HELLO, then every tick what a 1 kHz host sends, one COMMAND (a current that
 * changes every tick, so the amplifier is set every time). Each tick is timed in two parts:
 *   tick:    bridge_tick(): safety inputs, watchdog, the SAMPLE built, CRC'd, COBS-encoded and written to
 *            the UART, and the STATUS every 100 ms;
 *   receive: bridge_receive() of the COMMAND's 14 wire bytes: framing, COBS, CRC, checks, the clamp and the
 *            amplifier set.
 * Run under `-icount shift=0` QEMU advances its virtual clock 1 ns per instruction, and its STM32 timers
 * count that clock at 1 GHz, so TIM5 at prescaler 0 counts instructions. The result goes out through
 * semihosting (QEMU's stdout), then the program ends QEMU with its exit status.
 */
#include <stdint.h>

#include "bridge.h"
#include "frames.h"
#include "hal.h"
#include "stm32f4.h"

#define TICKS 5000u

static bridge_t bridge;

static uint32_t counter(void) { return TIM_CNT(TIM5_BASE); }

static void semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
}

static char *put_text(char *p, const char *s)
{
    while (*s) {
        *p++ = *s++;
    }
    return p;
}

static char *put_uint(char *p, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n) {
        *p++ = digits[--n];
    }
    return p;
}

struct stats {
    uint64_t sum;
    uint32_t max, min;
};

static void add(struct stats *s, uint32_t v)
{
    s->sum += v;
    if (v > s->max) {
        s->max = v;
    }
    if (v < s->min) {
        s->min = v;
    }
}

static char *put_stats(char *p, const char *name, const struct stats *s)
{
    p = put_text(p, name);
    p = put_text(p, "_mean=");
    p = put_uint(p, (uint32_t)(s->sum / TICKS));
    p = put_text(p, " ");
    p = put_text(p, name);
    p = put_text(p, "_min=");
    p = put_uint(p, s->min);
    p = put_text(p, " ");
    p = put_text(p, name);
    p = put_text(p, "_max=");
    p = put_uint(p, s->max);
    p = put_text(p, " ");
    return p;
}

int main(void)
{
    hal_init();
    bridge_config_t cfg = bridge_default_config();
    bridge_init(&bridge, &cfg);

    /* TIM5 free running at the model's clock: under -icount shift=0, one count per instruction */
    RCC_APB1ENR |= RCC_APB1ENR_TIM5EN;
    TIM_PSC(TIM5_BASE) = 0u;
    TIM_ARR(TIM5_BASE) = 0xFFFFFFFFu;
    TIM_EGR(TIM5_BASE) = 1u;
    TIM_CR1(TIM5_BASE) = 1u;

    uint8_t wire[SAS_MAX_WIRE_BYTES];
    uint8_t payload[SAS_MAX_PAYLOAD_BYTES];
    sas_hello_t hello = {.host_version = SAS_PROTOCOL_VERSION};
    sas_hello_pack(&hello, payload);
    size_t n = sas_frame_encode(SAS_TYPE_HELLO, 1, 0, payload, SAS_HELLO_PAYLOAD_BYTES, wire);
    bridge_receive(&bridge, wire, n, hal_time_us());

    struct stats tick = {0, 0, 0xFFFFFFFFu}, receive = {0, 0, 0xFFFFFFFFu}, empty = {0, 0, 0xFFFFFFFFu};
    uint32_t done = 0;
    while (done < TICKS) {
        uint32_t missed;
        if (!hal_tick_take(&missed)) {
            hal_idle();
            continue;
        }
        sas_command_t cmd = {.current_cmd_ma = (uint16_t)(done % 1000u)};
        sas_command_pack(&cmd, payload);
        n = sas_frame_encode(SAS_TYPE_COMMAND, (uint16_t)(done + 2u), 0, payload, SAS_COMMAND_PAYLOAD_BYTES, wire);
        uint32_t c0 = counter();
        uint32_t c1 = counter(); /* the cost of reading the counter itself, subtracted below */
        bridge_tick(&bridge, hal_time_us(), missed);
        uint32_t c2 = counter();
        bridge_receive(&bridge, wire, n, hal_time_us());
        uint32_t c3 = counter();
        add(&empty, c1 - c0);
        add(&tick, (c2 - c1) - (c1 - c0));
        add(&receive, (c3 - c2) - (c1 - c0));
        done++;
    }

    static char text[400];
    char *p = put_text(text, "BENCH ticks=");
    p = put_uint(p, TICKS);
    p = put_text(p, " ");
    p = put_stats(p, "tick", &tick);
    p = put_stats(p, "receive", &receive);
    p = put_stats(p, "counter", &empty);
    p = put_text(p, "watchdog_trips=");
    p = put_uint(p, bridge.counters.watchdog_trips);
    p = put_text(p, " frames_ok=");
    p = put_uint(p, bridge.counters.frames_ok);
    p = put_text(p, " tx_dropped=");
    p = put_uint(p, bridge.counters.tx_dropped);
    p = put_text(p, "\n");
    *p = '\0';
    semihost(0x04u, text); /* SYS_WRITE0 */
    /* SYS_EXIT with ADP_Stopped_ApplicationExit (on 32-bit ARM the reason itself, not a block): status 0 */
    semihost(0x18u, (const void *)0x20026u);
    for (;;) {
    }
}
