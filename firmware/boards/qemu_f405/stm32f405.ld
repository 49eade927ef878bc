/* STM32F405RG as QEMU 7.2's netduinoplus2 maps it: 1 MiB flash, 128 KiB SRAM (SRAM1 + SRAM2; the 64 KiB
 * CCM at 0x10000000 is not used). */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
STACK_SIZE = 8K;
INCLUDE common.ld
