/* crc8.h: CRC-8/SMBUS (polynomial 0x07, init 0, not reflected, no final xor), protocol v2's check. */
#ifndef CRAWLER_CRC8_H
#define CRAWLER_CRC8_H
#include <stdint.h>

uint8_t crc8_update(uint8_t crc, uint8_t byte);
uint8_t crc8(const uint8_t *data, uint8_t length);

#endif
