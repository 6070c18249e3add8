/* crc8.c: bitwise CRC-8/SMBUS; small and fast enough for 30-byte frames. */
#include "crc8.h"

uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
    crc ^= byte;
    for (uint8_t bit = 0; bit < 8; bit++)
        crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    return crc;
}

uint8_t crc8(const uint8_t *data, uint8_t length)
{
    uint8_t crc = 0;
    while (length--)
        crc = crc8_update(crc, *data++);
    return crc;
}
