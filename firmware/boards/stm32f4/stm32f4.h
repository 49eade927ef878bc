/* STM32F4 register definitions shared by the STM32F405 (QEMU netduinoplus2) and STM32F446 (NUCLEO-F446RE)
 * boards: only the registers and bits the bridge uses, each checked against RM0090 / RM0390 and the
 * Cortex-M4 generic user guide. Addresses are absolute, registers are accessed through REG32().
 *
 * Also the hooks each board provides to the shared code (startup.c, systick.c, uart.c).
 */
#ifndef SAS_STM32F4_H
#define SAS_STM32F4_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))
#define REG8(addr) (*(volatile uint8_t *)(uintptr_t)(addr))

/* ---- Cortex-M4 core peripherals ---------------------------------------------------------------- */
#define SYST_CSR REG32(0xE000E010u) /* SysTick control and status */
#define SYST_RVR REG32(0xE000E014u) /* reload value (24 bits) */
#define SYST_CVR REG32(0xE000E018u) /* current value (counts down) */
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2) /* 1 = processor clock */
#define SYST_CSR_COUNTFLAG (1u << 16)

#define NVIC_ISER(n) REG32(0xE000E100u + 4u * (n)) /* set-enable, 32 IRQs per register */
#define NVIC_ICPR(n) REG32(0xE000E280u + 4u * (n)) /* clear-pending */
#define NVIC_IPR(irq) REG8(0xE000E400u + (irq))    /* one priority byte per IRQ, 4 bits used (7:4) */

#define SCB_ICSR REG32(0xE000ED04u)
#define SCB_ICSR_PENDSTSET (1u << 26) /* SysTick pending */
#define SCB_VTOR REG32(0xE000ED08u)
#define SCB_SHPR3 REG32(0xE000ED20u) /* 31:24 SysTick priority, 23:16 PendSV */
#define SCB_CPACR REG32(0xE000ED88u) /* 23:20 CP10 and CP11 access (the FPU) */

#define CORE_DEMCR REG32(0xE000EDFCu)
#define DEMCR_TRCENA (1u << 24)
#define DWT_CTRL REG32(0xE0001000u)
#define DWT_CTRL_CYCCNTENA (1u << 0)
#define DWT_CYCCNT REG32(0xE0001004u)

#define DBGMCU_CR REG32(0xE0042004u)
#define DBGMCU_CR_DBG_SLEEP (1u << 0)

/* Priorities: 4 implemented bits, the upper nibble of the byte; lower value = more urgent. The host UART
 * must preempt the tick (one byte time at 921600 baud is 10.9 us and the USART holds one byte). */
#define PRIO_BYTE(p) ((uint8_t)((p) << 4))
#define PRIO_HOST_UART 1u
#define PRIO_SYSTICK 2u
#define PRIO_LOW 3u

/* IRQ numbers (identical on the F405 and F446) */
#define IRQ_ADC 18u
#define IRQ_TIM2 28u
#define IRQ_USART1 37u
#define IRQ_USART2 38u
#define IRQ_TIM5 50u
#define N_IRQ 97u /* the F446's vector count (the F405 has 82; the extra entries are harmless there) */

/* ---- STM32F4 peripherals ----------------------------------------------------------------------- */
/* APB1 */
#define TIM2_BASE 0x40000000u
#define TIM5_BASE 0x40000C00u
#define USART2_BASE 0x40004400u
#define PWR_BASE 0x40007000u
#define DAC_BASE 0x40007400u
/* APB2 */
#define USART1_BASE 0x40011000u
#define ADC1_BASE 0x40012000u
#define ADC_COMMON_BASE 0x40012300u
/* AHB1 */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIOC_BASE 0x40020800u
#define RCC_BASE 0x40023800u
#define FLASH_R_BASE 0x40023C00u

/* RCC */
#define RCC_CR REG32(RCC_BASE + 0x00u)
#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_HSEBYP (1u << 18)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR REG32(RCC_BASE + 0x04u)
#define RCC_PLLCFGR_M(m) ((uint32_t)(m) << 0)               /* 5:0, VCO input = source / M */
#define RCC_PLLCFGR_N(n) ((uint32_t)(n) << 6)               /* 14:6, VCO = input * N */
#define RCC_PLLCFGR_P(p) ((uint32_t)((p) / 2u - 1u) << 16)  /* 17:16, 2/4/6/8 -> 0..3 */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q) ((uint32_t)(q) << 24) /* 27:24 */
#define RCC_PLLCFGR_R(r) ((uint32_t)(r) << 28) /* 30:28 (F446 only) */
#define RCC_CFGR REG32(RCC_BASE + 0x08u)
#define RCC_CFGR_SW_MASK (3u << 0)
#define RCC_CFGR_SW_PLLP (2u << 0)
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLLP (2u << 2)
#define RCC_CFGR_HPRE_DIV1 (0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10)
#define RCC_CFGR_PPRE2_DIV2 (4u << 13)
#define RCC_AHB1ENR REG32(RCC_BASE + 0x30u)
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_AHB1ENR_GPIOCEN (1u << 2)
#define RCC_APB1ENR REG32(RCC_BASE + 0x40u)
#define RCC_APB1ENR_TIM2EN (1u << 0)
#define RCC_APB1ENR_TIM5EN (1u << 3)
#define RCC_APB1ENR_USART2EN (1u << 17)
#define RCC_APB1ENR_PWREN (1u << 28)
#define RCC_APB1ENR_DACEN (1u << 29)
#define RCC_APB2ENR REG32(RCC_BASE + 0x44u)
#define RCC_APB2ENR_USART1EN (1u << 4)
#define RCC_APB2ENR_ADC1EN (1u << 8)

/* PWR (voltage scaling and the F446's over-drive) */
#define PWR_CR REG32(PWR_BASE + 0x00u)
#define PWR_CR_VOS_MASK (3u << 14)
#define PWR_CR_VOS_SCALE1 (3u << 14)
#define PWR_CR_ODEN (1u << 16)
#define PWR_CR_ODSWEN (1u << 17)
#define PWR_CSR REG32(PWR_BASE + 0x04u)
#define PWR_CSR_ODRDY (1u << 16)
#define PWR_CSR_ODSWRDY (1u << 17)

/* Flash interface */
#define FLASH_ACR REG32(FLASH_R_BASE + 0x00u)
#define FLASH_ACR_LATENCY_MASK (0xFu << 0)
#define FLASH_ACR_LATENCY(ws) ((uint32_t)(ws) << 0)
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

/* GPIO (port = its base address) */
#define GPIO_MODER(port) REG32((port) + 0x00u)
#define GPIO_OTYPER(port) REG32((port) + 0x04u)
#define GPIO_OSPEEDR(port) REG32((port) + 0x08u)
#define GPIO_PUPDR(port) REG32((port) + 0x0Cu)
#define GPIO_IDR(port) REG32((port) + 0x10u)
#define GPIO_ODR(port) REG32((port) + 0x14u)
#define GPIO_BSRR(port) REG32((port) + 0x18u) /* 15:0 set, 31:16 reset */
#define GPIO_AFR(port, n) REG32((port) + 0x20u + 4u * (n)) /* n = 0: AFRL (pins 0-7), 1: AFRH */
#define GPIO_MODE_INPUT 0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u
#define GPIO_PULL_NONE 0u
#define GPIO_PULL_UP 1u
#define GPIO_PULL_DOWN 2u

/* USART (base = its address); the F4's USART has no FIFO: one data register each way */
#define USART_SR(b) REG32((b) + 0x00u)
#define USART_DR(b) REG32((b) + 0x04u)
#define USART_BRR(b) REG32((b) + 0x08u)
#define USART_CR1(b) REG32((b) + 0x0Cu)
#define USART_CR2(b) REG32((b) + 0x10u)
#define USART_CR3(b) REG32((b) + 0x14u)
#define USART_SR_PE (1u << 0)
#define USART_SR_FE (1u << 1)
#define USART_SR_NF (1u << 2)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TC (1u << 6)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)
/* BRR for 16x oversampling: mantissa 15:4, fraction 3:0, i.e. round(f_pclk / baud) */
#define USART_BRR_VALUE(pclk, baud) (((pclk) + (baud) / 2u) / (baud))

/* General-purpose timers TIM2..TIM5 (TIM2 and TIM5 are the 32-bit ones) */
#define TIM_CR1(b) REG32((b) + 0x00u)
#define TIM_SMCR(b) REG32((b) + 0x08u)
#define TIM_EGR(b) REG32((b) + 0x14u)
#define TIM_CCMR1(b) REG32((b) + 0x18u)
#define TIM_CCER(b) REG32((b) + 0x20u)
#define TIM_CNT(b) REG32((b) + 0x24u)
#define TIM_PSC(b) REG32((b) + 0x28u)
#define TIM_ARR(b) REG32((b) + 0x2Cu)
#define TIM_CR1_CEN (1u << 0)
#define TIM_SMCR_SMS_ENCODER3 (3u << 0) /* count on both TI1 and TI2 edges (x4) */
#define TIM_CCMR1_CC1S_TI1 (1u << 0)
#define TIM_CCMR1_IC1F(f) ((uint32_t)(f) << 4)
#define TIM_CCMR1_CC2S_TI2 (1u << 8)
#define TIM_CCMR1_IC2F(f) ((uint32_t)(f) << 12)
#define TIM_CCER_CC1E (1u << 0)
#define TIM_CCER_CC2E (1u << 4)
#define TIM_EGR_UG (1u << 0)

/* DAC */
#define DAC_CR REG32(DAC_BASE + 0x00u)
#define DAC_CR_EN1 (1u << 0) /* BOFF1 (bit 1) = 0: output buffer on; TEN1 (bit 2) = 0: no trigger */
#define DAC_DHR12R1 REG32(DAC_BASE + 0x08u)

/* ADC1 and the ADC common registers */
#define ADC1_SR REG32(ADC1_BASE + 0x00u)
#define ADC1_CR1 REG32(ADC1_BASE + 0x04u)
#define ADC1_CR2 REG32(ADC1_BASE + 0x08u)
#define ADC1_SMPR2 REG32(ADC1_BASE + 0x10u) /* channels 0-9, 3 bits each */
#define ADC1_SQR1 REG32(ADC1_BASE + 0x2Cu)  /* 23:20 L = conversions - 1 */
#define ADC1_SQR3 REG32(ADC1_BASE + 0x34u)  /* 4:0 SQ1 */
#define ADC1_DR REG32(ADC1_BASE + 0x4Cu)
#define ADC_SR_EOC (1u << 1)
#define ADC_CR2_ADON (1u << 0)
#define ADC_CR2_SWSTART (1u << 30)
#define ADC_CCR REG32(ADC_COMMON_BASE + 0x04u)
#define ADC_CCR_ADCPRE_MASK (3u << 16)
#define ADC_CCR_ADCPRE_DIV4 (1u << 16)

/* ---- helpers ----------------------------------------------------------------------------------- */
/* Mask interrupts, returning the previous PRIMASK for irq_restore (nests). */
static inline uint32_t irq_save(void)
{
    uint32_t primask;
    __asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask) : : "memory");
    return primask;
}

static inline void irq_restore(uint32_t primask)
{
    __asm volatile("msr primask, %0" : : "r"(primask) : "memory");
}

static inline void compiler_barrier(void)
{
    __asm volatile("" : : : "memory");
}

static inline void nvic_enable(uint32_t irq, uint32_t priority)
{
    NVIC_IPR(irq) = PRIO_BYTE(priority);
    NVIC_ICPR(irq >> 5) = 1u << (irq & 31u);
    NVIC_ISER(irq >> 5) = 1u << (irq & 31u);
}

static inline void gpio_mode(uint32_t port, uint32_t pin, uint32_t mode)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

static inline void gpio_pull(uint32_t port, uint32_t pin, uint32_t pull)
{
    GPIO_PUPDR(port) = (GPIO_PUPDR(port) & ~(3u << (2u * pin))) | (pull << (2u * pin));
}

/* Alternate function af on pin, then the pin in AF mode (the AF is selected before the pin switches). */
static inline void gpio_af(uint32_t port, uint32_t pin, uint32_t af)
{
    uint32_t shift = 4u * (pin & 7u);
    GPIO_AFR(port, pin >> 3) = (GPIO_AFR(port, pin >> 3) & ~(0xFu << shift)) | (af << shift);
    gpio_mode(port, pin, GPIO_MODE_AF);
}

static inline void gpio_write(uint32_t port, uint32_t pin, int high)
{
    GPIO_BSRR(port) = high ? (1u << pin) : (1u << (pin + 16u));
}

static inline int gpio_read(uint32_t port, uint32_t pin)
{
    return (int)((GPIO_IDR(port) >> pin) & 1u);
}

/* The DWT cycle counter (the real board only: QEMU 7.2 does not model the DWT). Enable it once with
 * dwt_cycles_enable(); dwt_cycles() wraps every 2^32 cycles (23.9 s at 180 MHz). */
static inline void dwt_cycles_enable(void)
{
    CORE_DEMCR |= DEMCR_TRCENA;
    DWT_CYCCNT = 0;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
}

static inline uint32_t dwt_cycles(void)
{
    return DWT_CYCCNT;
}

/* ---- board hooks (each board defines these) ---------------------------------------------------- */
/* Called by the SysTick handler (1 kHz) first, before the tick is marked pending; returns the control
 * periods this interrupt stands for (1; more when the board's own clock saw interrupts coalesce). */
uint32_t board_tick(void);
/* Called (interrupts masked) when hal_tick_take hands out one of those extra periods, late. */
void board_tick_late(void);
/* Called by every fault and unexpected interrupt handler: make the output safe (amplifier off). */
void board_fault(void);

/* Shared SysTick code (systick.c). */
void systick_start(void);
/* Ticks that fired while one was already pending (the main loop is late), since the last take. */
uint32_t systick_untaken(void);
/* A microsecond clock from SysTick (ms count + the counter's position), wrapping at 2^32 us. */
uint32_t systick_time_us(void);

#endif
