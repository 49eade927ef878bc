/* NUCLEO-F446RE (STM32F446RE): clocks and the amplifier's analog scaling. */
#ifndef SAS_BOARD_H
#define SAS_BOARD_H

/* SYSCLK 180 MHz from the PLL (HSE 8 MHz bypass from the ST-LINK's MCO, HSI 16 MHz if that is absent),
 * AHB 180 MHz, APB1 45 MHz (timers 90 MHz), APB2 90 MHz. */
#define BOARD_SYSCLK_HZ 180000000u
#define BOARD_PCLK1_HZ 45000000u
#define BOARD_PCLK2_HZ 90000000u
#define BOARD_NAME "nucleo_f446"

/* The amplifier's analog interface, 0..3.3 V on the DAC and the ADC. Set these to the amplifier's own
 * scaling (its command input and its current monitor output): the board's default is 1 V per A, so a
 * 1 A current limit is 1.0 V and the range ends at 3.3 A. */
#define BOARD_VREF_MV 3300u
#define BOARD_AMP_CMD_MV_PER_A 1000u /* DAC volts per commanded amp */
#define BOARD_AMP_MON_MV_PER_A 1000u /* monitor volts per measured amp */

#endif
