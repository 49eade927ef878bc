/* HAL of the real board: NUCLEO-F446RE (STM32F446RE, Cortex-M4F at 180 MHz).
 *
 * Pins (Arduino names on the Nucleo's headers; PA15 is on the ST morpho header CN7 pin 17):
 *
 *   signal                      pin    AF   direction / mode                       header
 *   host link USART2_TX         PA2    AF7  out (to the ST-LINK virtual COM port)  -
 *   host link USART2_RX         PA3    AF7  in, pull-up                            -
 *   arm encoder A  (TIM2_CH1)   PA15   AF1  in, pull-up                            CN7-17
 *   arm encoder B  (TIM2_CH2)   PB3    AF1  in, pull-up                            D3
 *   drum encoder A (TIM5_CH1)   PA0    AF2  in, pull-up                            A0
 *   drum encoder B (TIM5_CH2)   PA1    AF2  in, pull-up                            A1
 *   amplifier command (DAC1)    PA4    -    analog out, 0..3.3 V                   A2
 *   amplifier current monitor   PB0    -    analog in (ADC1_IN8), 0..3.3 V         A3
 *   amplifier enable            PB5    -    out, push-pull, low = disabled         D4
 *   emergency stop              PA8    -    in, pull-up: high = stopped            D7
 *   amplifier fault             PA9    -    in, pull-up: low = fault               D8
 *   user LED LD2                PA5    -    out, push-pull                         D13
 *
 * Host link: 921600 baud 8N1 (45 MHz / 49: 918367 baud, -0.35 %), interrupt-driven ring buffers.
 * Encoders: 32-bit TIM2 (arm) and TIM5 (drum) in encoder mode 3, counting every edge of both channels
 * (x4: a 1024-line encoder gives 4096 counts/rev), input filter 8 samples at 90 MHz; zero at power-up.
 * PB3 is also the SWO trace pin, PA15 JTDI: SWD (PA13, PA14) still works, JTAG and SWO do not.
 * Amplifier: command on DAC channel 1, monitor on ADC1, both scaled by board.h (default 1 V per A: set
 * it to the amplifier's input and monitor scaling). The enable pin is driven low first thing in
 * hal_init (wire a pull-down on the amplifier's enable input for the time before that: a floating pin
 * after reset). The emergency stop is a normally-closed button to ground: closed (low) = run, pressed or
 * a broken wire (high through the pull-up) = stopped. The fault input is the amplifier's active-low
 * output (open drain or push-pull); unconnected, it reads "no fault".
 * Measured current: one ADC conversion per tick, started in the SysTick handler and read at the next.
 * LED: on while the amplifier is enabled; otherwise a 1 Hz blink, 10 Hz for a second after the output
 * went off on a fault or a bad frame.
 * Safety beyond the core: the output is never enabled while the e-stop input reads "stopped", and it goes
 * off when the main loop has not taken a tick for STALL_TICKS ms, or on any fault exception.
 * DWT cycle counter: enabled in hal_init, read with dwt_cycles() (stm32f4.h) to time a tick.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "hal.h"
#include "stm32f4.h"
#include "uart.h"

#define BAUD 921600u
#define STALL_TICKS 100u

#define AMP_EN_PORT GPIOB_BASE
#define AMP_EN_PIN 5u
#define LED_PORT GPIOA_BASE
#define LED_PIN 5u
#define ESTOP_PORT GPIOA_BASE
#define ESTOP_PIN 8u
#define FAULT_PORT GPIOA_BASE
#define FAULT_PIN 9u
#define ADC_CHANNEL_MON 8u /* PB0 */

struct uart board_host_uart; /* USART2 */

static volatile bool amp_enabled;
static volatile uint16_t adc_raw;
static volatile uint32_t led_fast_until_ms;
static uint32_t led_ms;

static void amplifier_off(void)
{
    gpio_write(AMP_EN_PORT, AMP_EN_PIN, 0);
    DAC_DHR12R1 = 0u;
    amp_enabled = false;
}

/* ---- clocks ------------------------------------------------------------------------------------ */
static void clock_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_PWREN;
    (void)RCC_APB1ENR; /* the enable takes effect before the PWR access */
    PWR_CR = (PWR_CR & ~PWR_CR_VOS_MASK) | PWR_CR_VOS_SCALE1; /* writable while the PLL is off */

    /* HSE in bypass: the ST-LINK's 8 MHz MCO on PH0 (the Nucleo's default solder bridges). */
    RCC_CR |= RCC_CR_HSEBYP;
    RCC_CR |= RCC_CR_HSEON;
    bool hse = false;
    for (uint32_t n = 0; n < 200000u && !hse; n++) {
        hse = (RCC_CR & RCC_CR_HSERDY) != 0u;
    }
    uint32_t pllcfgr = RCC_PLLCFGR_N(180) | RCC_PLLCFGR_P(2) | RCC_PLLCFGR_Q(8) | RCC_PLLCFGR_R(2);
    if (hse) {
        pllcfgr |= RCC_PLLCFGR_SRC_HSE | RCC_PLLCFGR_M(4); /* 8 MHz / 4 = 2 MHz VCO input */
    } else {
        RCC_CR &= ~(RCC_CR_HSEON | RCC_CR_HSEBYP);
        pllcfgr |= RCC_PLLCFGR_M(8); /* HSI 16 MHz / 8 = 2 MHz */
    }
    RCC_PLLCFGR = pllcfgr; /* VCO 360 MHz, SYSCLK = VCO / 2 = 180 MHz, Q: 45 MHz, R: 180 MHz */
    RCC_CR |= RCC_CR_PLLON;

    /* Over-drive, needed above 168 MHz (RM0390 5.1.4: after PLLON, before the switch). */
    PWR_CR |= PWR_CR_ODEN;
    while (!(PWR_CSR & PWR_CSR_ODRDY)) {
    }
    PWR_CR |= PWR_CR_ODSWEN;
    while (!(PWR_CSR & PWR_CSR_ODSWRDY)) {
    }
    while (!(RCC_CR & RCC_CR_PLLRDY)) {
    }

    /* 5 wait states for 150 < HCLK <= 180 MHz at 2.7..3.6 V, with prefetch and the ART caches. */
    FLASH_ACR = FLASH_ACR_LATENCY(5) | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    while ((FLASH_ACR & FLASH_ACR_LATENCY_MASK) != FLASH_ACR_LATENCY(5)) {
    }
    RCC_CFGR = RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2; /* APB1 45, APB2 90 MHz */
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLLP;
    while ((RCC_CFGR & RCC_CFGR_SWS_MASK) != RCC_CFGR_SWS_PLLP) {
    }
}

/* ---- peripherals ------------------------------------------------------------------------------- */
static void encoder_init(uint32_t tim)
{
    TIM_CR1(tim) = 0u;
    TIM_SMCR(tim) = TIM_SMCR_SMS_ENCODER3;
    TIM_CCMR1(tim) = TIM_CCMR1_CC1S_TI1 | TIM_CCMR1_IC1F(3) | TIM_CCMR1_CC2S_TI2 | TIM_CCMR1_IC2F(3);
    TIM_CCER(tim) = TIM_CCER_CC1E | TIM_CCER_CC2E; /* both inputs non-inverted */
    TIM_PSC(tim) = 0u;
    TIM_ARR(tim) = 0xFFFFFFFFu;
    TIM_EGR(tim) = TIM_EGR_UG; /* load PSC and ARR, counter to 0 */
    TIM_CNT(tim) = 0u;
    TIM_CR1(tim) = TIM_CR1_CEN;
}

static void gpio_input_pullup(uint32_t port, uint32_t pin)
{
    gpio_pull(port, pin, GPIO_PULL_UP);
    gpio_mode(port, pin, GPIO_MODE_INPUT);
}

static void gpio_af_pullup(uint32_t port, uint32_t pin, uint32_t af)
{
    gpio_pull(port, pin, GPIO_PULL_UP);
    gpio_af(port, pin, af);
}

void hal_init(void)
{
    /* Amplifier enable low before anything else (GPIO clocks run from reset, on the HSI). */
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN;
    (void)RCC_AHB1ENR;
    gpio_write(AMP_EN_PORT, AMP_EN_PIN, 0);
    GPIO_OTYPER(AMP_EN_PORT) &= ~(1u << AMP_EN_PIN);
    gpio_mode(AMP_EN_PORT, AMP_EN_PIN, GPIO_MODE_OUTPUT);
    amp_enabled = false;

    clock_init();
    DBGMCU_CR |= DBGMCU_CR_DBG_SLEEP; /* the debugger keeps working through hal_idle's WFI */
    dwt_cycles_enable();

    RCC_APB1ENR |= RCC_APB1ENR_TIM2EN | RCC_APB1ENR_TIM5EN | RCC_APB1ENR_USART2EN | RCC_APB1ENR_DACEN;
    RCC_APB2ENR |= RCC_APB2ENR_ADC1EN;
    (void)RCC_APB2ENR;

    gpio_write(LED_PORT, LED_PIN, 0);
    gpio_mode(LED_PORT, LED_PIN, GPIO_MODE_OUTPUT);
    gpio_input_pullup(ESTOP_PORT, ESTOP_PIN);
    gpio_input_pullup(FAULT_PORT, FAULT_PIN);
    gpio_af_pullup(GPIOA_BASE, 15u, 1u); /* TIM2_CH1 */
    gpio_af_pullup(GPIOB_BASE, 3u, 1u);  /* TIM2_CH2 */
    gpio_af_pullup(GPIOA_BASE, 0u, 2u);  /* TIM5_CH1 */
    gpio_af_pullup(GPIOA_BASE, 1u, 2u);  /* TIM5_CH2 */
    gpio_mode(GPIOA_BASE, 4u, GPIO_MODE_ANALOG); /* DAC_OUT1 */
    gpio_mode(GPIOB_BASE, 0u, GPIO_MODE_ANALOG); /* ADC12_IN8 */
    gpio_af(GPIOA_BASE, 2u, 7u);                 /* USART2_TX */
    gpio_af_pullup(GPIOA_BASE, 3u, 7u);          /* USART2_RX */

    encoder_init(TIM2_BASE);
    encoder_init(TIM5_BASE);

    DAC_DHR12R1 = 0u;
    DAC_CR = DAC_CR_EN1; /* output buffer on, no trigger: DHR goes to the output at once */

    ADC_CCR = (ADC_CCR & ~ADC_CCR_ADCPRE_MASK) | ADC_CCR_ADCPRE_DIV4; /* ADCCLK = 90 / 4 = 22.5 MHz */
    ADC1_CR1 = 0u;                                                    /* 12 bits, one channel */
    ADC1_SMPR2 = 7u << (3u * ADC_CHANNEL_MON);                        /* 480 cycles: 22 us a conversion */
    ADC1_SQR1 = 0u;                                                   /* one conversion */
    ADC1_SQR3 = ADC_CHANNEL_MON;
    ADC1_CR2 = ADC_CR2_ADON; /* single conversion, right aligned; the first starts at the first tick */

    uart_init(&board_host_uart, USART2_BASE, USART_BRR_VALUE(BOARD_PCLK1_HZ, BAUD));
    nvic_enable(IRQ_USART2, PRIO_HOST_UART);
    systick_start();
}

void USART2_IRQHandler(void)
{
    uart_isr(&board_host_uart);
}

/* ---- board hooks ------------------------------------------------------------------------------- */
uint32_t board_tick(void)
{
    if (ADC1_SR & ADC_SR_EOC) {
        adc_raw = (uint16_t)(ADC1_DR & 0xFFFu); /* reading DR clears EOC */
    }
    ADC1_CR2 |= ADC_CR2_SWSTART;

    if (systick_untaken() >= STALL_TICKS) {
        amplifier_off(); /* the main loop is stuck: the next hal_amplifier_set() restores the output */
    }

    led_ms++;
    bool on;
    if (amp_enabled) {
        on = true;
    } else if ((int32_t)(led_fast_until_ms - led_ms) > 0) {
        on = (led_ms / 50u) & 1u;
    } else {
        on = (led_ms / 500u) & 1u;
    }
    gpio_write(LED_PORT, LED_PIN, on);
    return 1u;
}

void board_tick_late(void)
{
    /* never called: every SysTick interrupt here is one period */
}

void board_fault(void)
{
    amplifier_off();
    gpio_write(LED_PORT, LED_PIN, 1);
}

/* ---- HAL --------------------------------------------------------------------------------------- */
uint32_t hal_time_us(void)
{
    return systick_time_us();
}

int32_t hal_arm_count(void)
{
    return (int32_t)TIM_CNT(TIM2_BASE);
}

int32_t hal_drum_count(void)
{
    return (int32_t)TIM_CNT(TIM5_BASE);
}

void hal_amplifier_set(uint16_t current_ma, bool enable)
{
    if (!enable || hal_estop_active()) {
        amplifier_off(); /* enable first, then the command */
        return;
    }
    uint32_t code = (uint32_t)(((uint64_t)current_ma * BOARD_AMP_CMD_MV_PER_A * 4095u + 500u * BOARD_VREF_MV) /
                               (1000u * BOARD_VREF_MV));
    DAC_DHR12R1 = code > 4095u ? 4095u : code; /* the command first, then the enable */
    gpio_write(AMP_EN_PORT, AMP_EN_PIN, 1);
    amp_enabled = true;
}

int16_t hal_current_meas_ma(void)
{
    uint32_t ma = (uint32_t)(((uint64_t)adc_raw * BOARD_VREF_MV * 1000u) / (4095u * BOARD_AMP_MON_MV_PER_A));
    return (int16_t)(ma > INT16_MAX ? INT16_MAX : ma);
}

bool hal_estop_active(void)
{
    return gpio_read(ESTOP_PORT, ESTOP_PIN) != 0; /* open contact or broken wire: stopped */
}

bool hal_amplifier_fault(void)
{
    return gpio_read(FAULT_PORT, FAULT_PIN) == 0;
}

void hal_event(enum hal_event event, uint32_t detail, uint32_t now_us)
{
    (void)detail;
    if (event == HAL_EVENT_OUTPUT_OFF || event == HAL_EVENT_BAD_FRAME) {
        led_fast_until_ms = led_ms + 1000u;
    }
    (void)now_us;
}
