/* encoder.h: an incremental quadrature encoder on D2 (A, INT0) and D3 (B, INT1).
 *
 * Both channels interrupt on every edge and a state table decodes the direction, so each
 * edge is one tick (4 ticks per slot of the disc). A switch from D4 to GND inverts the
 * count (the paper's DIP switch: the robot then learns to walk the other way). */
#ifndef CRAWLER_ENCODER_H
#define CRAWLER_ENCODER_H
#include <stdint.h>

void encoder_init(void);
/* Start counting from zero. */
void encoder_clear(void);
/* The ticks counted since encoder_clear(), inverted if the switch is closed. */
int16_t encoder_ticks(void);

#endif
