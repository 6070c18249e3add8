/* uart.c: a 64-byte receive ring filled by the RX interrupt; sending busy-waits (replies are
 * at most 8 bytes, about 4 ms at 19,200 baud, and the host waits for them anyway). */
#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "config.h"

#define RX_SIZE 64  /* a power of two */

static volatile uint8_t rx_ring[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;

void uart_init(void)
{
    UCSR0A = _BV(U2X0);  /* double speed: 16 MHz / (8 * 104) = 19,231 baud, 0.2 % off */
    UBRR0 = (uint16_t)(F_CPU / (8UL * BAUD) - 1);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  /* 8N1 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

ISR(USART_RX_vect)
{
    uint8_t byte = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1) & (RX_SIZE - 1));
    if (next != rx_tail) {  /* full: the byte is lost, and the frame's check will say so */
        rx_ring[rx_head] = byte;
        rx_head = next;
    }
}

int16_t uart_read(void)
{
    if (rx_tail == rx_head)
        return -1;
    uint8_t byte = rx_ring[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1) & (RX_SIZE - 1));
    return byte;
}

void uart_idle(void)
{
    /* With interrupts off, check and sleep: `sei` takes effect after the next instruction,
     * so a byte that arrives between the check and the sleep still wakes us at once. */
    cli();
    if (rx_tail == rx_head) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
}

void uart_write(const uint8_t *data, uint8_t length)
{
    while (length--) {
        loop_until_bit_is_set(UCSR0A, UDRE0);
        UDR0 = *data++;
    }
}
