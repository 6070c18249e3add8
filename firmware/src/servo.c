/* servo.c: Timer1 in normal mode, prescaler 8 (one count = 0.5 us at 16 MHz). The compare-A
 * interrupt walks through three phases a frame: pulse on D9, pulse on D10, pause until the
 * frame is over. A new width is taken at the start of a frame, so no pulse is ever cut. */
#include "servo.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <util/atomic.h>

#include "config.h"

#define COUNTS_PER_US 2
#define FRAME_COUNTS ((uint16_t)(FRAME_US * COUNTS_PER_US))

static volatile uint16_t width[2];      /* counts, for D9 and D10 */
static volatile uint32_t frames;
static volatile uint16_t frame_start;   /* TCNT1 when the current frame began */
static volatile uint8_t phase;

ISR(TIMER1_COMPA_vect)
{
    switch (phase) {
    case 0:  /* a frame starts: the D9 pulse */
        frame_start = OCR1A;
        frames++;
        PORTB |= _BV(PB1);
        OCR1A = (uint16_t)(frame_start + width[0]);
        phase = 1;
        break;
    case 1:  /* the D10 pulse */
        PORTB = (uint8_t)((PORTB & ~_BV(PB1)) | _BV(PB2));
        OCR1A = (uint16_t)(OCR1A + width[1]);
        phase = 2;
        break;
    default:  /* rest until the next frame */
        PORTB &= (uint8_t)~_BV(PB2);
        OCR1A = (uint16_t)(frame_start + FRAME_COUNTS);
        phase = 0;
        break;
    }
}

void servo_init(uint16_t pulse_a_us, uint16_t pulse_b_us)
{
    PORTB &= (uint8_t)~(_BV(PB1) | _BV(PB2));
    DDRB |= _BV(PB1) | _BV(PB2);
    width[0] = (uint16_t)(pulse_a_us * COUNTS_PER_US);
    width[1] = (uint16_t)(pulse_b_us * COUNTS_PER_US);
    phase = 0;
    TCCR1A = 0;
    TCCR1B = _BV(CS11);
    OCR1A = (uint16_t)(TCNT1 + 100);
    TIFR1 = _BV(OCF1A);
    TIMSK1 = _BV(OCIE1A);
    set_sleep_mode(SLEEP_MODE_IDLE);
}

void servo_set(uint8_t pin, uint16_t pulse_us)
{
    uint16_t counts = (uint16_t)(pulse_us * COUNTS_PER_US);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { width[pin == SERVO_PIN_A ? 0 : 1] = counts; }
}

void servo_wait_frame(void)
{
    uint32_t start;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { start = frames; }
    for (;;) {
        cli();  /* check and sleep with interrupts off: see uart_idle() */
        if (frames != start) {
            sei();
            return;
        }
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
}

uint32_t clock_us(void)
{
    uint32_t f;
    uint16_t since;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        f = frames;
        since = (uint16_t)(TCNT1 - frame_start);
    }
    return f * FRAME_US + since / COUNTS_PER_US;
}
