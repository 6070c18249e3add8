/* protocol.h: the crawler protocol (v1 and v2, docs/protocol.md) as pure bytes, no hardware.
 *
 * The parser is stateless about the version: every frame says its own. A frame that starts
 * with 0xA5 is v2 (seq, type, len, data, CRC-8), a known command type starts a v1 frame, and
 * 0x30 0x01 <version> is a HELLO. Any other byte is dropped, so the parser resynchronises by
 * itself after noise. A v2 frame that fails a check is dropped whole (its bytes are never read
 * as v1 commands) and becomes a NAK; a v2 length above MAX_DATA cannot be framed, so that
 * 0xA5 is dropped as noise. It only cuts and checks frames; main.c carries them out.
 * crawlerlib.robot.protocol.FrameParser (the virtual robot's) cuts streams the same way:
 * tests/firmware/test_firmware_parser.py compares the two. */
#ifndef CRAWLER_PROTOCOL_H
#define CRAWLER_PROTOCOL_H
#include <stdint.h>

enum {
    CMD_WALK_AND_RETURN = 0x1B,
    CMD_GET_CURRENT_STATE = 0x1E,
    CMD_SET_SERVO_POSITION = 0x20,
    CMD_HELLO = 0x30,
    V2_SYNC = 0xA5,
    V2_NAK = 0x15,
};

enum {  /* NAK codes (v2 only) */
    NAK_BAD_CRC = 0x01,
    NAK_UNKNOWN_COMMAND = 0x02,
    NAK_BAD_LENGTH = 0x03,
    NAK_IMPOSSIBLE = 0x04,
};

#define MAX_DATA 24                 /* SET_SERVO_POSITION's six int32 */
#define MAX_FRAME (5 + MAX_DATA)    /* v2: sync, seq, type, len, data, crc */
#define HIGHEST_VERSION 2

typedef enum {
    EVENT_NONE,     /* nothing complete yet */
    EVENT_COMMAND,  /* a checked command: version, seq (v2), type, data */
    EVENT_HELLO,    /* a HELLO: data[0] = the version to answer with */
    EVENT_NAK,      /* a v2 frame that failed a check: seq and nak_code */
} event_kind_t;

typedef struct {
    event_kind_t kind;
    uint8_t version;  /* 1 or 2: the framing of the reply */
    uint8_t seq;
    uint8_t type;
    uint8_t length;
    uint8_t nak_code;
    uint8_t data[MAX_DATA];
} event_t;

typedef struct {
    uint8_t buffer[MAX_FRAME];
    uint8_t count;
    uint16_t dropped;  /* bytes thrown away (noise, torn frames) */
} parser_t;

void parser_init(parser_t *parser);
/* Add one received byte (a full buffer drops its oldest byte first). */
void parser_push(parser_t *parser, uint8_t byte);
/* The next complete event from the buffered bytes, or EVENT_NONE; call until EVENT_NONE. */
event_kind_t parser_next(parser_t *parser, event_t *event);
/* Forget a partial frame (main.c calls it TORN_FRAME_US after the last byte). */
void parser_discard(parser_t *parser);

/* The data length of a command type, or -1 for an unknown type. */
int8_t command_length(uint8_t type);

/* Replies, written into out[]; each returns the number of bytes.
 * A state reply is [type][3][x][y][reward] in v1, A5 seq type 3 x y reward crc in v2. */
uint8_t build_state_reply(uint8_t *out, const event_t *request, uint8_t x, uint8_t y, int8_t reward);
uint8_t build_nak(uint8_t *out, uint8_t seq, uint8_t code);
uint8_t build_hello_reply(uint8_t *out, uint8_t version);

/* A big-endian int32 from four data bytes (SET_SERVO_POSITION). */
int32_t read_int32_be(const uint8_t *data);

#endif
