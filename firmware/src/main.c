/* main.c: the crawler firmware's main loop. Read bytes, cut them into frames, carry out the
 * command, reply in the framing of the request (docs/protocol.md, "Robot side").
 *
 *   WALK_AND_RETURN 0x1B     move one joint one position; reply x, y and the ticks counted
 *   GET_CURRENT_STATE 0x1E   reply x, y and reward 0; nothing moves
 *   SET_SERVO_POSITION 0x20  servo ids (9 = D9, 10 = D10) and pulse widths in us of
 *                            position 0 and position 4 of both joints; reply x, y, 0
 *   HELLO 0x30               reply 0x30 0x01 2: this firmware speaks protocol v2
 *
 * v1 has no way to say "no": an impossible walk or a rejected servo setup is answered
 * with the unchanged state and reward 0, and a bad frame gets no answer. v2 answers
 * those with a NAK (bad CRC 1, unknown command 2, bad length 3, not done 4). */
#include <avr/interrupt.h>

#include "config.h"
#include "encoder.h"
#include "joints.h"
#include "protocol.h"
#include "servo.h"
#include "uart.h"

static parser_t parser;

static int8_t saturate(int16_t ticks)
{
    if (ticks > 127)
        return 127;
    if (ticks < -128)
        return -128;
    return (int8_t)ticks;
}

/* Carry out a checked command and send its one reply. */
static void execute(const event_t *request)
{
    uint8_t reply[MAX_FRAME];
    int8_t reward = 0;
    uint8_t done = 1;
    if (request->type == CMD_WALK_AND_RETURN) {
        reward = saturate(joints_walk(request->data[0], &done));
    } else if (request->type == CMD_SET_SERVO_POSITION) {
        int32_t values[6];
        for (uint8_t i = 0; i < 6; i++)
            values[i] = read_int32_be(request->data + 4 * i);
        done = joints_setup(values);
    }
    uint8_t size;
    if (!done && request->version == 2)
        size = build_nak(reply, request->seq, NAK_IMPOSSIBLE);
    else
        size = build_state_reply(reply, request, joints_x(), joints_y(), reward);
    uart_write(reply, size);
}

static void handle(const event_t *event)
{
    uint8_t reply[MAX_FRAME];
    switch (event->kind) {
    case EVENT_COMMAND:
        execute(event);
        break;
    case EVENT_HELLO:
        uart_write(reply, build_hello_reply(reply, event->data[0]));
        break;
    case EVENT_NAK:
        uart_write(reply, build_nak(reply, event->seq, event->nak_code));
        break;
    case EVENT_NONE:
        break;
    }
}

int main(void)
{
    parser_init(&parser);
    uart_init();
    encoder_init();
    joints_init();
    sei();
    uint32_t last_byte_us = clock_us();
    for (;;) {
        int16_t byte = uart_read();
        if (byte >= 0) {
            uint32_t now = clock_us();
            if (parser.count > 0 && now - last_byte_us > TORN_FRAME_US)
                parser_discard(&parser);  /* the frame so far is torn: this byte starts anew */
            parser_push(&parser, (uint8_t)byte);
            last_byte_us = now;
            event_t event;
            while (parser_next(&parser, &event) != EVENT_NONE) {
                handle(&event);
                last_byte_us = clock_us();  /* a move takes time: the rest is not torn */
            }
            continue;
        }
        if (parser.count > 0 && clock_us() - last_byte_us > TORN_FRAME_US)
            parser_discard(&parser);
        uart_idle();
    }
}
