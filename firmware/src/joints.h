/* joints.h: the two joints, their calibration and smooth moves between grid positions.
 *
 * Joint x (the forearm, columns A..E) and joint y (the upper arm, rows 0..4, row 0 = arm up)
 * each have POSITIONS positions. Position i of a joint is the pulse width
 * min + (max - min) * i / (POSITIONS - 1) microseconds, on the output pin the joint's servo
 * id names (9 = D9, 10 = D10). SET_SERVO_POSITION sets id, min and max of both joints. */
#ifndef CRAWLER_JOINTS_H
#define CRAWLER_JOINTS_H
#include <stdint.h>

typedef struct {
    uint8_t pin;        /* SERVO_PIN_A or SERVO_PIN_B */
    uint16_t min_us;    /* pulse width at position 0 */
    uint16_t max_us;    /* pulse width at position POSITIONS - 1 */
} joint_setup_t;

typedef struct {
    joint_setup_t x, y;
} servo_setup_t;

/* Load the calibration from the EEPROM (or the defaults) and put both servos at (0, 0). */
void joints_init(void);
uint8_t joints_x(void);
uint8_t joints_y(void);
/* Move one position in direction `action` (UP 0, DOWN 1, LEFT 2, RIGHT 3), smoothly, and
 * return the encoder ticks counted during the move. Returns 0 and leaves `moved` 0 if the
 * move is impossible (off the grid, or not an action). */
int16_t joints_walk(uint8_t action, uint8_t *moved);
/* Check a setup from SET_SERVO_POSITION's six numbers; on success use it, store it in the
 * EEPROM, move both servos (smoothly) to the current position under it, and return 1. */
uint8_t joints_setup(const int32_t values[6]);

#endif
