/* encoder.c: quadrature decoding by a 16-entry table indexed by (old state, new state). */
#include "encoder.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "config.h"

/* state = A | B << 1; forward (A leads B) is 0 -> 1 -> 3 -> 2 -> 0. A jump over a state
 * (both channels changed at once) cannot be decoded and counts 0. */
static const int8_t STEP[16] = {
    0, +1, -1, 0,
    -1, 0, 0, +1,
    +1, 0, 0, -1,
    0, -1, +1, 0,
};

static volatile int16_t ticks;
static volatile uint8_t last_state;

static uint8_t read_state(void)
{
    uint8_t pins = PIND;
    return (uint8_t)(((pins >> ENCODER_A_BIT) & 1) | (((pins >> ENCODER_B_BIT) & 1) << 1));
}

ISR(INT0_vect)
{
    uint8_t state = read_state();
    int16_t next = (int16_t)(ticks + STEP[(last_state << 2) | state]);
    last_state = state;
    ticks = next;
}

ISR(INT1_vect, ISR_ALIASOF(INT0_vect));

void encoder_init(void)
{
    DDRD &= (uint8_t)~(_BV(ENCODER_A_BIT) | _BV(ENCODER_B_BIT) | _BV(INVERT_BIT));
    PORTD |= _BV(ENCODER_A_BIT) | _BV(ENCODER_B_BIT) | _BV(INVERT_BIT);  /* pull-ups */
    last_state = read_state();
    EICRA = _BV(ISC00) | _BV(ISC10);  /* any edge */
    EIFR = _BV(INTF0) | _BV(INTF1);
    EIMSK = _BV(INT0) | _BV(INT1);
}

void encoder_clear(void)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { ticks = 0; }
}

int16_t encoder_ticks(void)
{
    int16_t counted;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { counted = ticks; }
    if (bit_is_clear(PIND, INVERT_BIT))
        counted = (int16_t)-counted;
    return counted;
}
