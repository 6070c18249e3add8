/* config.h: the crawler's pins, timing and limits. Every number here can be changed
 * on the make command line, e.g. `make MOVE_FRAMES=8` (see ../Makefile and docs/hardware.md). */
#ifndef CRAWLER_CONFIG_H
#define CRAWLER_CONFIG_H

/* The grid: each joint has this many positions (the paper's robot: 5 x 5). */
#define POSITIONS 5

/* One servo frame (the period of the pulses): 20 ms is what every hobby servo expects. */
#ifndef FRAME_US
#define FRAME_US 20000UL
#endif

/* A move sweeps the servo over this many frames (smoothly, one step a frame); the firmware
 * waits for the last of them to be sent, then SETTLE_FRAMES more frames so the body rolls
 * out before it reads the encoder. A walk takes (MOVE_FRAMES + 1 + SETTLE_FRAMES) frames. */
#ifndef MOVE_FRAMES
#define MOVE_FRAMES 5
#endif
#ifndef SETTLE_FRAMES
#define SETTLE_FRAMES 2
#endif

/* Both pulses go out one after the other in each frame, with room to spare. */
#if FRAME_US < 2 * 2500 + 1000
#error "FRAME_US must leave room for two 2.5 ms pulses (at least 6000 us)"
#endif

/* A partial frame not completed within this many us of its last byte is discarded. */
#define TORN_FRAME_US 100000UL

/* Hobby-servo pulse widths (microseconds) that SET_SERVO_POSITION may set. */
#define PULSE_LIMIT_MIN_US 500
#define PULSE_LIMIT_MAX_US 2500
/* Power-on range of both joints until SET_SERVO_POSITION (or the EEPROM) says otherwise. */
#define PULSE_DEFAULT_MIN_US 1000
#define PULSE_DEFAULT_MAX_US 2000

/* Servo ids in SET_SERVO_POSITION are the Arduino pin numbers of the two servo outputs. */
#define SERVO_PIN_A 9   /* PB1 = OC1A */
#define SERVO_PIN_B 10  /* PB2 = OC1B */

/* Pins (ATmega328P port bits; Arduino Uno/Nano numbers in the comments). */
#define ENCODER_A_BIT 2   /* PD2 = D2 = INT0 */
#define ENCODER_B_BIT 3   /* PD3 = D3 = INT1 */
#define INVERT_BIT 4      /* PD4 = D4: switch to GND = count the other way */
#define LED_BIT 5         /* PB5 = D13: lit while a joint moves */

#define BAUD 19200UL

#endif
