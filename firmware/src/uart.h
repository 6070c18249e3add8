/* uart.h: USART0 at 19,200 baud 8N1, received bytes buffered by an interrupt. */
#ifndef CRAWLER_UART_H
#define CRAWLER_UART_H
#include <stdint.h>

void uart_init(void);
/* The next received byte (0..255), or -1 if none is waiting. */
int16_t uart_read(void);
/* Sleep until the next interrupt, unless a received byte is already waiting. */
void uart_idle(void);
/* Send bytes; returns when the last one is in the transmitter. */
void uart_write(const uint8_t *data, uint8_t length);

#endif
