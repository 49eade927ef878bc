#include "crc16.h"

#include "wire_format.h"

/* A 16-entry table, one nibble at a time: 32 bytes of flash, about half the cost of bit by bit. */
static const uint16_t NIBBLE[16] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
};

uint16_t sas_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = SAS_CRC16_INIT;
    for (size_t i = 0; i < n; i++) {
        crc = (uint16_t)((crc << 4) ^ NIBBLE[(crc >> 12) ^ (data[i] >> 4)]);
        crc = (uint16_t)((crc << 4) ^ NIBBLE[(crc >> 12) ^ (data[i] & 0x0Fu)]);
    }
    return crc;
}
