/* Vector table and reset code for the STM32F4 boards (Cortex-M4F).
 *
 * Reset_Handler enables the FPU (the code is built for the hard-float ABI), points VTOR at the table,
 * copies .data from flash, zeroes .bss and calls main(). The stack sits at the bottom of RAM (see
 * common.ld), so an overflow faults instead of overwriting data. Every exception or interrupt without a
 * handler ends in Default_Handler, which asks the board to make its output safe and then stops.
 */
#include <stdint.h>

#include "stm32f4.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

#define WEAK_HANDLER(name) void name(void) __attribute__((weak, alias("Default_Handler")))
WEAK_HANDLER(NMI_Handler);
WEAK_HANDLER(HardFault_Handler);
WEAK_HANDLER(MemManage_Handler);
WEAK_HANDLER(BusFault_Handler);
WEAK_HANDLER(UsageFault_Handler);
WEAK_HANDLER(SVC_Handler);
WEAK_HANDLER(DebugMon_Handler);
WEAK_HANDLER(PendSV_Handler);
WEAK_HANDLER(SysTick_Handler);
WEAK_HANDLER(ADC_IRQHandler);
WEAK_HANDLER(TIM2_IRQHandler);
WEAK_HANDLER(USART1_IRQHandler);
WEAK_HANDLER(USART2_IRQHandler);
WEAK_HANDLER(TIM5_IRQHandler);

typedef void (*vector_t)(void);

/* Every IRQ slot first gets Default_Handler, then the named ones override their slot. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector"), used)) const vector_t vector_table[16u + N_IRQ] = {
    [0] = (vector_t)(uintptr_t)_estack,
    [1] = Reset_Handler,
    [2] = NMI_Handler,
    [3] = HardFault_Handler,
    [4] = MemManage_Handler,
    [5] = BusFault_Handler,
    [6] = UsageFault_Handler,
    [11] = SVC_Handler,
    [12] = DebugMon_Handler,
    [14] = PendSV_Handler,
    [15] = SysTick_Handler,
    [16 ... 16u + N_IRQ - 1u] = Default_Handler,
    [16u + IRQ_ADC] = ADC_IRQHandler,
    [16u + IRQ_TIM2] = TIM2_IRQHandler,
    [16u + IRQ_USART1] = USART1_IRQHandler,
    [16u + IRQ_USART2] = USART2_IRQHandler,
    [16u + IRQ_TIM5] = TIM5_IRQHandler,
};
#pragma GCC diagnostic pop

void Reset_Handler(void)
{
    SCB_CPACR |= 0xFu << 20; /* CP10 and CP11: full access, before any floating-point instruction */
    __asm volatile("dsb\n\tisb" : : : "memory");
    SCB_VTOR = (uint32_t)(uintptr_t)vector_table;

    const uint32_t *src = _sidata;
    for (uint32_t *dst = _sdata; dst < _edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = _sbss; dst < _ebss;) {
        *dst++ = 0u;
    }

    (void)main();
    Default_Handler(); /* main never returns; if it does, the output goes off */
}

void Default_Handler(void)
{
    board_fault();
    for (;;) {
    }
}
