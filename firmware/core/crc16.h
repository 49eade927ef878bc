/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, xorout 0; check 0x29B1 for "123456789"). */
#ifndef SAS_CRC16_H
#define SAS_CRC16_H

#include <stddef.h>
#include <stdint.h>

uint16_t sas_crc16(const uint8_t *data, size_t n);

#endif
