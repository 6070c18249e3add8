/* joints.c: positions, calibration (kept in the EEPROM) and smooth moves. */
#include "joints.h"

#include <avr/eeprom.h>
#include <avr/io.h>

#include "config.h"
#include "crc8.h"
#include "encoder.h"
#include "servo.h"

#define SETUP_MAGIC 0xC1  /* the EEPROM record's format, version 1 */

typedef struct {
    uint8_t magic;
    servo_setup_t setup;
    uint8_t crc;
} stored_setup_t;

static stored_setup_t EEMEM stored;
static servo_setup_t setup;
static uint8_t x, y;

static uint16_t pulse_at(const joint_setup_t *joint, uint8_t position)
{
    uint32_t span = (uint32_t)(joint->max_us - joint->min_us);
    return (uint16_t)(joint->min_us + span * position / (POSITIONS - 1));
}

static uint8_t valid_joint(int32_t pin, int32_t min_us, int32_t max_us)
{
    return (pin == SERVO_PIN_A || pin == SERVO_PIN_B) && min_us >= PULSE_LIMIT_MIN_US &&
           max_us <= PULSE_LIMIT_MAX_US && min_us < max_us;
}

static uint8_t valid_setup(const servo_setup_t *s)
{
    return valid_joint(s->x.pin, s->x.min_us, s->x.max_us) &&
           valid_joint(s->y.pin, s->y.min_us, s->y.max_us) && s->x.pin != s->y.pin;
}

static void load_setup(void)
{
    stored_setup_t record;
    eeprom_read_block(&record, &stored, sizeof(record));
    if (record.magic == SETUP_MAGIC && valid_setup(&record.setup) &&
        crc8((const uint8_t *)&record.setup, sizeof(record.setup)) == record.crc) {
        setup = record.setup;
        return;
    }
    setup.x = (joint_setup_t){SERVO_PIN_A, PULSE_DEFAULT_MIN_US, PULSE_DEFAULT_MAX_US};
    setup.y = (joint_setup_t){SERVO_PIN_B, PULSE_DEFAULT_MIN_US, PULSE_DEFAULT_MAX_US};
}

static void save_setup(void)
{
    stored_setup_t record = {SETUP_MAGIC, setup, 0};
    record.crc = crc8((const uint8_t *)&record.setup, sizeof(record.setup));
    eeprom_update_block(&record, &stored, sizeof(record));
}

void joints_init(void)
{
    load_setup();
    x = y = 0;
    uint16_t a = setup.x.pin == SERVO_PIN_A ? pulse_at(&setup.x, 0) : pulse_at(&setup.y, 0);
    uint16_t b = setup.x.pin == SERVO_PIN_B ? pulse_at(&setup.x, 0) : pulse_at(&setup.y, 0);
    servo_init(a, b);
    DDRB |= _BV(LED_BIT);
}

uint8_t joints_x(void) { return x; }
uint8_t joints_y(void) { return y; }

/* Sweep both joints from pulse widths (ax, ay) to (bx, by) in MOVE_FRAMES frames, one step
 * a frame; then wait for the frame that carries the last width to be over (the servo has
 * its final command), and SETTLE_FRAMES more frames while the body rolls out. */
static void sweep(uint16_t ax, uint16_t ay, uint16_t bx, uint16_t by)
{
    PORTB |= _BV(LED_BIT);
    for (uint8_t i = 1; i <= MOVE_FRAMES; i++) {
        servo_set(setup.x.pin, (uint16_t)(ax + ((int32_t)bx - ax) * i / MOVE_FRAMES));
        servo_set(setup.y.pin, (uint16_t)(ay + ((int32_t)by - ay) * i / MOVE_FRAMES));
        servo_wait_frame();  /* the frame that starts now sends step i */
    }
    for (uint8_t i = 0; i < 1 + SETTLE_FRAMES; i++)
        servo_wait_frame();
    PORTB &= (uint8_t)~_BV(LED_BIT);
}

int16_t joints_walk(uint8_t action, uint8_t *moved)
{
    int8_t dx = 0, dy = 0;
    switch (action) {
    case 0: dy = -1; break;  /* UP */
    case 1: dy = +1; break;  /* DOWN */
    case 2: dx = -1; break;  /* LEFT */
    case 3: dx = +1; break;  /* RIGHT */
    default: *moved = 0; return 0;
    }
    int8_t nx = (int8_t)(x + dx), ny = (int8_t)(y + dy);
    if (nx < 0 || nx >= POSITIONS || ny < 0 || ny >= POSITIONS) {
        *moved = 0;
        return 0;
    }
    encoder_clear();
    sweep(pulse_at(&setup.x, x), pulse_at(&setup.y, y),
          pulse_at(&setup.x, (uint8_t)nx), pulse_at(&setup.y, (uint8_t)ny));
    x = (uint8_t)nx;
    y = (uint8_t)ny;
    *moved = 1;
    return encoder_ticks();
}

uint8_t joints_setup(const int32_t values[6])
{
    if (!valid_joint(values[0], values[1], values[2]) ||
        !valid_joint(values[3], values[4], values[5]) || values[0] == values[3])
        return 0;
    servo_setup_t next = {
        {(uint8_t)values[0], (uint16_t)values[1], (uint16_t)values[2]},
        {(uint8_t)values[3], (uint16_t)values[4], (uint16_t)values[5]},
    };
    uint16_t ax = pulse_at(&setup.x, x), ay = pulse_at(&setup.y, y);
    uint8_t swapped = next.x.pin != setup.x.pin;
    setup = next;
    save_setup();
    if (swapped) {  /* the outputs changed roles: each output starts from its own width */
        uint16_t t = ax; ax = ay; ay = t;
    }
    sweep(ax, ay, pulse_at(&setup.x, x), pulse_at(&setup.y, y));
    return 1;
}
