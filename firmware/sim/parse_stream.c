/* parse_stream.c: the firmware's frame parser (src/protocol.c) on this computer, for tests.
 * Reads bytes from stdin until EOF, feeds them one by one, and prints one line per event:
 *   cmd VERSION SEQ TYPE DATAHEX     hello VERSION     nak SEQ CODE
 * (numbers in decimal, DATAHEX "-" when empty). */
#include <stdio.h>

#include "../src/protocol.h"

int main(void)
{
    parser_t parser;
    event_t event;
    int byte;
    parser_init(&parser);
    while ((byte = getchar()) != EOF) {
        parser_push(&parser, (uint8_t)byte);
        while (parser_next(&parser, &event) != EVENT_NONE) {
            if (event.kind == EVENT_COMMAND) {
                printf("cmd %u %u %u ", event.version, event.seq, event.type);
                if (event.length == 0)
                    putchar('-');
                for (uint8_t i = 0; i < event.length; i++)
                    printf("%02x", event.data[i]);
                putchar('\n');
            } else if (event.kind == EVENT_HELLO) {
                printf("hello %u\n", event.data[0]);
            } else {
                printf("nak %u %u\n", event.seq, event.nak_code);
            }
        }
    }
    return 0;
}
