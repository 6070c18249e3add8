/* servo.h: two hobby servos on D9 and D10, and the firmware's clock, both from Timer1.
 *
 * Timer1 counts freely in 0.5 us steps and its compare-A interrupt makes the pulses, one
 * servo after the other, every FRAME_US (the way Arduino's Servo library does it; Debian
 * ships no Servo library). Each frame start also ticks the clock. */
#ifndef CRAWLER_SERVO_H
#define CRAWLER_SERVO_H
#include <stdint.h>

void servo_init(uint16_t pulse_a_us, uint16_t pulse_b_us);
/* Set the pulse width of output SERVO_PIN_A or SERVO_PIN_B from the next frame on. */
void servo_set(uint8_t pin, uint16_t pulse_us);
/* Sleep until the next frame starts (sleeping saves power, and time in simavr). */
void servo_wait_frame(void);
/* Microseconds since power-on (wraps after 71 minutes: compare differences only). */
uint32_t clock_us(void);

#endif
