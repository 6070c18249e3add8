/* protocol.c: frame cutting and checking for v1 and v2; see protocol.h. */
#include "protocol.h"

#include <string.h>

#include "crc8.h"

void parser_init(parser_t *parser)
{
    memset(parser, 0, sizeof(*parser));
}

void parser_push(parser_t *parser, uint8_t byte)
{
    if (parser->count == MAX_FRAME) {  /* cannot happen with MAX_FRAME-sized frames; be safe */
        memmove(parser->buffer, parser->buffer + 1, MAX_FRAME - 1);
        parser->count--;
        parser->dropped++;
    }
    parser->buffer[parser->count++] = byte;
}

void parser_discard(parser_t *parser)
{
    parser->dropped += parser->count;
    parser->count = 0;
}

int8_t command_length(uint8_t type)
{
    switch (type) {
    case CMD_WALK_AND_RETURN: return 1;
    case CMD_GET_CURRENT_STATE: return 0;
    case CMD_SET_SERVO_POSITION: return 24;
    default: return -1;
    }
}

static void consume(parser_t *parser, uint8_t n)
{
    memmove(parser->buffer, parser->buffer + n, parser->count - n);
    parser->count -= n;
}

static void drop_first(parser_t *parser)
{
    consume(parser, 1);
    parser->dropped++;
}

static event_kind_t nak(parser_t *parser, event_t *event, uint8_t code, uint8_t size)
{
    event->kind = EVENT_NAK;
    event->version = 2;
    event->seq = parser->buffer[1];
    event->type = parser->buffer[2];
    event->nak_code = code;
    consume(parser, size);
    return EVENT_NAK;
}

/* A v2 frame at the start of the buffer. The CRC is checked before anything else, so a
 * damaged frame is answered "bad CRC" and never read as a command. */
static event_kind_t next_v2(parser_t *parser, event_t *event, int *need_more)
{
    const uint8_t *b = parser->buffer;
    if (parser->count < 4) { *need_more = 1; return EVENT_NONE; }
    uint8_t length = b[3];
    if (length > MAX_DATA) {  /* no command is that long: no frame starts here after all */
        drop_first(parser);
        return EVENT_NONE;
    }
    uint8_t size = (uint8_t)(5 + length);
    if (parser->count < size) { *need_more = 1; return EVENT_NONE; }
    if (crc8(b + 1, (uint8_t)(3 + length)) != b[size - 1])
        return nak(parser, event, NAK_BAD_CRC, size);
    int8_t expected = command_length(b[2]);
    if (expected < 0)
        return nak(parser, event, NAK_UNKNOWN_COMMAND, size);
    if (expected != length)
        return nak(parser, event, NAK_BAD_LENGTH, size);
    event->kind = EVENT_COMMAND;
    event->version = 2;
    event->seq = b[1];
    event->type = b[2];
    event->length = length;
    memcpy(event->data, b + 4, length);
    consume(parser, size);
    return EVENT_COMMAND;
}

/* A v1 frame: a bad length byte means the first byte was noise (v1 has no NAK). */
static event_kind_t next_v1(parser_t *parser, event_t *event, int *need_more)
{
    const uint8_t *b = parser->buffer;
    uint8_t length = (uint8_t)command_length(b[0]);
    if (parser->count < 2) { *need_more = 1; return EVENT_NONE; }
    if (b[1] != length) { drop_first(parser); return EVENT_NONE; }
    if (parser->count < 2 + length) { *need_more = 1; return EVENT_NONE; }
    event->kind = EVENT_COMMAND;
    event->version = 1;
    event->seq = 0;
    event->type = b[0];
    event->length = length;
    memcpy(event->data, b + 2, length);
    consume(parser, (uint8_t)(2 + length));
    return EVENT_COMMAND;
}

/* HELLO 0x30 0x01 <highest version the host speaks>: answered with the version we will speak. */
static event_kind_t next_hello(parser_t *parser, event_t *event, int *need_more)
{
    const uint8_t *b = parser->buffer;
    if (parser->count < 2) { *need_more = 1; return EVENT_NONE; }
    if (b[1] != 1) { drop_first(parser); return EVENT_NONE; }
    if (parser->count < 3) { *need_more = 1; return EVENT_NONE; }
    if (b[2] == 0) { drop_first(parser); return EVENT_NONE; }
    event->kind = EVENT_HELLO;
    event->version = 1;
    event->type = CMD_HELLO;
    event->length = 1;
    event->data[0] = b[2] < HIGHEST_VERSION ? b[2] : HIGHEST_VERSION;
    consume(parser, 3);
    return EVENT_HELLO;
}

event_kind_t parser_next(parser_t *parser, event_t *event)
{
    while (parser->count > 0) {
        int need_more = 0;
        event_kind_t kind;
        uint8_t first = parser->buffer[0];
        if (first == V2_SYNC)
            kind = next_v2(parser, event, &need_more);
        else if (command_length(first) >= 0)
            kind = next_v1(parser, event, &need_more);
        else if (first == CMD_HELLO)
            kind = next_hello(parser, event, &need_more);
        else {
            drop_first(parser);
            continue;
        }
        if (kind != EVENT_NONE || need_more)
            return kind;
    }
    return EVENT_NONE;
}

uint8_t build_state_reply(uint8_t *out, const event_t *request, uint8_t x, uint8_t y, int8_t reward)
{
    if (request->version == 1) {
        out[0] = request->type;
        out[1] = 3;
        out[2] = x;
        out[3] = y;
        out[4] = (uint8_t)reward;
        return 5;
    }
    out[0] = V2_SYNC;
    out[1] = request->seq;
    out[2] = request->type;
    out[3] = 3;
    out[4] = x;
    out[5] = y;
    out[6] = (uint8_t)reward;
    out[7] = crc8(out + 1, 6);
    return 8;
}

uint8_t build_nak(uint8_t *out, uint8_t seq, uint8_t code)
{
    out[0] = V2_SYNC;
    out[1] = seq;
    out[2] = V2_NAK;
    out[3] = 1;
    out[4] = code;
    out[5] = crc8(out + 1, 4);
    return 6;
}

uint8_t build_hello_reply(uint8_t *out, uint8_t version)
{
    out[0] = CMD_HELLO;
    out[1] = 1;
    out[2] = version;
    return 3;
}

int32_t read_int32_be(const uint8_t *data)
{
    return (int32_t)(((uint32_t)data[0] << 24) | ((uint32_t)data[1] << 16) |
                     ((uint32_t)data[2] << 8) | (uint32_t)data[3]);
}
