/* QEMU 7.2 netduinoplus2 (STM32F405RG): the constants the shared STM32F4 code needs. */
#ifndef SAS_BOARD_H
#define SAS_BOARD_H

/* The machine's SYSCLK, which also clocks SysTick with CLKSOURCE = 1 (the reference clock is /8).
 * QEMU has no RCC model: the clock is fixed, nothing to configure. Measured against the wall clock with
 * SysTick free running: 168.2 MHz with CLKSOURCE = 1, 21.0 MHz with CLKSOURCE = 0. */
#define BOARD_SYSCLK_HZ 168000000u
#define BOARD_NAME "qemu_f405"

#endif
