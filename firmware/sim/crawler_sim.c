/* crawler_sim.c: the crawler firmware in simavr, with a simulated body.
 *
 * It loads the firmware's ELF into an ATmega328P at 16 MHz and connects UART0 to a
 * pseudo-terminal with simavr's uart_pty part, so the project's driver talks to it like to
 * a robot on a USB serial port. The body: it measures the servo pulse widths on D9 and D10,
 * turns them into joint positions, and during each move from one grid cell to the next it
 * sends the ticks of a reward table as quadrature pulses to the encoder pins D2 and D3,
 * spread over the move as the joint sweeps. It keeps its own log of the moves.
 *
 *   crawler_sim FIRMWARE.elf --table TABLE --link PATH [--log FILE] [--speed K] [--invert]
 *               [--eeprom FILE] [--setup XPIN XMIN XMAX YPIN YMIN YMAX]
 *
 *   --table  the ticks of every move: a line "crawler-reward-table 1", a line "ROWS COLS",
 *            then one line per cell "row col up down left right" (whole numbers)
 *   --link   a symbolic link to the pty, made for this run (the driver opens it)
 *   --log    append one line per move: "from_row from_col action to_row to_col ticks"
 *   --speed  the simulated time may run at most K times as fast as the wall clock
 *            (default 1: like the real robot; 0: as fast as the computer can, which
 *            makes 100 ms of firmware time pass in a few wall-clock ms: a frame that
 *            the computer delivers in two pieces may then be discarded as torn)
 *   --invert the inversion switch (D4) is closed
 *   --eeprom FILE  the EEPROM's 1024 bytes: loaded at start if FILE exists, saved at exit
 *            (so a calibration survives a "power cycle", as on a board)
 *   --setup XPIN XMIN XMAX YPIN YMIN YMAX  the calibration the body starts with (default
 *            9 1000 2000 10 1000 2000, the firmware's power-on default)
 *
 * On stdout it prints "ready PTY LINK", then "move ..." for every move (as in the log).
 * On stdin it understands "state" (prints "state T_US RX_BYTES LAST_RX_US PIN9_US PIN10_US
 * MOVES": times in simulated microseconds, a width 0 until a pulse was measured),
 * "setup XPIN XMIN XMAX YPIN YMIN YMAX" (the calibration the firmware is about to get with
 * SET_SERVO_POSITION, so the body reads the new pulse widths right) and "quit". It also stops when stdin closes (so run it in a terminal
 * of its own, or keep its stdin open), on Ctrl-C and on SIGTERM, and removes its link.
 *
 * Debian's simavr 1.6 uart_pty stalls on a single write of 512 bytes or more until the
 * firmware sends something; the driver never writes that much at once.
 */
#define _DEFAULT_SOURCE
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_time.h"
#include "uart_pty.h"

#define GRID 5
#define N_ACTIONS 4
#define EDGE_US 20        /* one encoder edge every 20 us while ticks are due */
#define SETTLED_US 10     /* a pulse within 10 us of a position's width is at that position:
                           * more than an interrupt's delay of a pulse edge, less than the
                           * smallest step of a sweep */

enum { UP, DOWN, LEFT, RIGHT };

typedef struct {
    int pin;              /* 9 or 10 */
    double min_us, max_us;
} joint_t;

static avr_t *avr;
static uart_pty_t pty;
static int table[GRID][GRID][N_ACTIONS];
static FILE *move_log;

static joint_t joint_x = {9, 1000, 2000}, joint_y = {10, 1000, 2000};
static double width_us[11];          /* last pulse width on pins 9 and 10 (or assumed) */
static int measured[11];             /* a pulse has been measured on the pin */
static avr_cycle_count_t rise_at[11];
static int recalibrating;            /* after "setup": wait until the pins match the new setup */

static int row, col;                 /* the body's cell while no move is going on */
static int moving, action, move_total, move_sent;
static int pending_ticks, encoder_state = 3;  /* at rest with both channels high */
static long moves;

static unsigned long rx_bytes;
static avr_cycle_count_t last_rx;

static void die(const char *message)
{
    fprintf(stderr, "crawler_sim: %s\n", message);
    exit(2);
}

static double now_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e6 + t.tv_nsec / 1e3;
}

static unsigned long long avr_us(avr_cycle_count_t cycles)
{
    return (unsigned long long)(cycles / (avr->frequency / 1000000));
}

static void read_table(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        die("cannot open the reward table");
    int version, rows, cols;
    if (fscanf(f, "crawler-reward-table %d %d %d", &version, &rows, &cols) != 3 || version != 1)
        die("the reward table must start with 'crawler-reward-table 1' and 'ROWS COLS'");
    if (rows != GRID || cols != GRID)
        die("the reward table must be 5 x 5 (the firmware's grid)");
    for (int n = 0; n < GRID * GRID; n++) {
        int r, c, t[N_ACTIONS];
        if (fscanf(f, "%d %d %d %d %d %d", &r, &c, &t[0], &t[1], &t[2], &t[3]) != 6 ||
            r < 0 || r >= GRID || c < 0 || c >= GRID)
            die("a reward table line must be 'row col up down left right'");
        for (int a = 0; a < N_ACTIONS; a++) {
            if (t[a] < -10000 || t[a] > 10000)
                die("a reward table entry must be between -10000 and 10000 ticks");
            table[r][c][a] = t[a];
        }
    }
    fclose(f);
}

/* --- the encoder ------------------------------------------------------------------------ */

static void set_encoder_pins(void)
{
    /* state = A | B << 1; forward is 0 -> 1 -> 3 -> 2 -> 0, as the firmware decodes it */
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2), encoder_state & 1);
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3), (encoder_state >> 1) & 1);
}

static avr_cycle_count_t encoder_edge(avr_t *a, avr_cycle_count_t when, void *param)
{
    static const int forward[4] = {1, 3, 0, 2}, backward[4] = {2, 0, 3, 1};
    (void)a;
    (void)param;
    if (pending_ticks == 0)
        return 0;
    encoder_state = pending_ticks > 0 ? forward[encoder_state] : backward[encoder_state];
    pending_ticks += pending_ticks > 0 ? -1 : 1;
    set_encoder_pins();
    return pending_ticks ? when + avr_usec_to_cycles(avr, EDGE_US) : 0;
}

static void send_ticks(int n)
{
    int idle = pending_ticks == 0;
    pending_ticks += n;
    if (idle && pending_ticks)
        avr_cycle_timer_register_usec(avr, EDGE_US, encoder_edge, NULL);
}

/* --- the body: pulse widths to positions, moves to ticks ----------------------------------- */

/* The pulse width of position i of a joint, as the firmware computes it. */
static double width_at(const joint_t *j, int i)
{
    return j->min_us + (double)(int)((j->max_us - j->min_us) * i / (GRID - 1));
}

/* How far the joint's pulse is from position i, in microseconds. */
static double off(const joint_t *j, int i)
{
    return width_us[j->pin] - width_at(j, i);
}

static void finish_move(void)
{
    int to_row = row + (action == DOWN) - (action == UP);
    int to_col = col + (action == RIGHT) - (action == LEFT);
    printf("move %d %d %d %d %d %d\n", row, col, action, to_row, to_col, move_total);
    if (move_log) {
        fprintf(move_log, "%d %d %d %d %d %d\n", row, col, action, to_row, to_col, move_total);
        fflush(move_log);
    }
    row = to_row;
    col = to_col;
    moving = 0;
    moves++;
}

/* Called once a frame for each pin, when its pulse ends. */
static void body_update(void)
{
    int settled = fabs(off(&joint_x, col)) <= SETTLED_US && fabs(off(&joint_y, row)) <= SETTLED_US;
    if (recalibrating) {
        recalibrating = !settled;
        return;
    }
    if (!moving) {
        if (settled)
            return;
        double dx = off(&joint_x, col), dy = off(&joint_y, row);
        action = fabs(dx) > fabs(dy) ? (dx > 0 ? RIGHT : LEFT) : (dy > 0 ? DOWN : UP);
        int to_row = row + (action == DOWN) - (action == UP);
        int to_col = col + (action == RIGHT) - (action == LEFT);
        if (to_row < 0 || to_row >= GRID || to_col < 0 || to_col >= GRID) {
            fprintf(stderr, "crawler_sim: a joint left the grid at %d %d\n", row, col);
            return;
        }
        moving = 1;
        move_total = table[row][col][action];
        move_sent = 0;
    }
    const joint_t *j = (action == LEFT || action == RIGHT) ? &joint_x : &joint_y;
    int from = j == &joint_x ? col : row;
    int to = from + ((action == RIGHT || action == DOWN) ? 1 : -1);
    int arrived = fabs(off(j, to)) <= SETTLED_US;
    double done = off(j, from) / (width_at(j, to) - width_at(j, from));
    done = arrived ? 1 : done < 0 ? 0 : done > 1 ? 1 : done;
    int due = (int)lround(done * move_total);
    send_ticks(due - move_sent);
    move_sent = due;
    if (arrived)
        finish_move();
}

static void servo_pin_changed(avr_irq_t *irq, uint32_t value, void *param)
{
    int pin = (int)(intptr_t)param;
    if (value && !irq->value) {
        rise_at[pin] = avr->cycle;
    } else if (!value && irq->value && rise_at[pin]) {
        double width = (double)(avr->cycle - rise_at[pin]) * 1e6 / avr->frequency;
        if (width < 400 || width > 3000)  /* not a servo pulse (the pins being set up) */
            return;
        width_us[pin] = width;
        measured[pin] = 1;
        body_update();
    }
}

static void uart_byte_in(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    rx_bytes++;
    last_rx = avr->cycle;
}

/* --- commands on stdin ------------------------------------------------------------------ */

static void command(char *line)
{
    int xp, yp;
    double x0, x1, y0, y1;
    if (strncmp(line, "state", 5) == 0) {
        printf("state %llu %lu %llu %.1f %.1f %ld\n", avr_us(avr->cycle), rx_bytes,
               avr_us(last_rx), measured[9] ? width_us[9] : 0, measured[10] ? width_us[10] : 0,
               moves);
    } else if (sscanf(line, "setup %d %lf %lf %d %lf %lf", &xp, &x0, &x1, &yp, &y0, &y1) == 6) {
        joint_x = (joint_t){xp, x0, x1};
        joint_y = (joint_t){yp, y0, y1};
        recalibrating = 1;
        printf("setup ok\n");
    } else if (strncmp(line, "quit", 4) == 0) {
        exit(0);
    } else {
        printf("error unknown command\n");
    }
}

static void poll_stdin(void)
{
    static char buffer[256];
    static size_t used;
    struct pollfd p = {0, POLLIN, 0};
    if (poll(&p, 1, 0) <= 0)
        return;
    ssize_t n = read(0, buffer + used, sizeof(buffer) - 1 - used);
    if (n <= 0)
        exit(0);  /* the test that started us is gone */
    used += (size_t)n;
    buffer[used] = 0;
    char *end;
    while ((end = strchr(buffer, '\n'))) {
        *end = 0;
        command(buffer);
        used -= (size_t)(end + 1 - buffer);
        memmove(buffer, end + 1, used + 1);
    }
    if (used == sizeof(buffer) - 1)
        used = 0;
}

/* The switch and the encoder drive their pins; simavr lets the firmware's pull-ups (set
 * when it starts) override that, so drive them again once the firmware is up. */
static int invert;

static avr_cycle_count_t drive_inputs(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    avr_raise_irq(avr_io_getirq(a, AVR_IOCTL_IOPORT_GETIRQ('D'), 4), invert ? 0 : 1);
    set_encoder_pins();
    return 0;
}

static const char *link_made;
static const char *eeprom_path;

#define EEPROM_SIZE 1024

static void load_eeprom(void)
{
    uint8_t bytes[EEPROM_SIZE];
    FILE *f = fopen(eeprom_path, "rb");
    if (!f)
        return;  /* a new board: the EEPROM is erased */
    size_t n = fread(bytes, 1, sizeof(bytes), f);
    fclose(f);
    if (n != sizeof(bytes))
        die("the --eeprom file must hold 1024 bytes");
    avr_eeprom_desc_t desc = {bytes, 0, sizeof(bytes)};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &desc);
}

static void save_eeprom(void)
{
    uint8_t bytes[EEPROM_SIZE];
    avr_eeprom_desc_t desc = {bytes, 0, sizeof(bytes)};
    char temporary[4096];
    snprintf(temporary, sizeof(temporary), "%s.tmp", eeprom_path);
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &desc);
    FILE *f = fopen(temporary, "wb");
    if (!f || fwrite(bytes, 1, sizeof(bytes), f) != sizeof(bytes) || fclose(f) != 0 ||
        rename(temporary, eeprom_path) != 0)
        fprintf(stderr, "crawler_sim: cannot save the --eeprom file\n");
}

static void remove_link(void)
{
    if (link_made)
        unlink(link_made);
}

static void stop(int signal_number)
{
    (void)signal_number;
    exit(0);  /* runs remove_link */
}

/* Sleeping firmware skips ahead to its next event; the main loop keeps the pace. */
static void no_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    (void)a;
    (void)how_long;
}

#define USAGE "usage: crawler_sim FIRMWARE.elf --table TABLE --link PATH [--log FILE] " \
              "[--speed K] [--invert] [--eeprom FILE] [--setup XPIN XMIN XMAX YPIN YMIN YMAX]"

int main(int argc, char **argv)
{
    const char *elf = NULL, *table_path = NULL, *link_path = NULL, *log_path = NULL;
    double speed = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--table") && i + 1 < argc) table_path = argv[++i];
        else if (!strcmp(argv[i], "--link") && i + 1 < argc) link_path = argv[++i];
        else if (!strcmp(argv[i], "--log") && i + 1 < argc) log_path = argv[++i];
        else if (!strcmp(argv[i], "--speed") && i + 1 < argc) speed = atof(argv[++i]);
        else if (!strcmp(argv[i], "--invert")) invert = 1;
        else if (!strcmp(argv[i], "--eeprom") && i + 1 < argc) eeprom_path = argv[++i];
        else if (!strcmp(argv[i], "--setup") && i + 6 < argc) {
            joint_x = (joint_t){atoi(argv[i + 1]), atof(argv[i + 2]), atof(argv[i + 3])};
            joint_y = (joint_t){atoi(argv[i + 4]), atof(argv[i + 5]), atof(argv[i + 6])};
            i += 6;
        }
        else if (argv[i][0] != '-' && !elf) elf = argv[i];
        else die(USAGE);
    }
    if (!elf || !table_path || !link_path)
        die(USAGE);
    if ((joint_x.pin != 9 && joint_x.pin != 10) || (joint_y.pin != 9 && joint_y.pin != 10) ||
        joint_x.pin == joint_y.pin || joint_x.min_us >= joint_x.max_us ||
        joint_y.min_us >= joint_y.max_us)
        die("--setup needs pins 9 and 10 (one each) and min < max");
    if (speed < 0)
        die("--speed must be 0 (no limit) or more");
    read_table(table_path);
    if (log_path && !(move_log = fopen(log_path, "a")))
        die("cannot open the move log");
    setvbuf(stdout, NULL, _IOLBF, 0);

    elf_firmware_t firmware;
    memset(&firmware, 0, sizeof(firmware));
    if (elf_read_firmware(elf, &firmware) != 0)
        die("cannot read the firmware ELF");
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        die("simavr has no atmega328p");
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &firmware);
    avr->sleep = no_sleep;
    if (eeprom_path) {
        load_eeprom();  /* after the ELF, whose .eeprom section would overwrite it */
        atexit(save_eeprom);
    }

    /* uart_pty always links /tmp/simavr-uart0 as well: keep our own link, drop that one
     * if it is ours, so that runs side by side never share a name. */
    uart_pty_init(avr, &pty);
    uart_pty_connect(&pty, '0');
    char target[128];
    ssize_t n = readlink("/tmp/simavr-uart0", target, sizeof(target) - 1);
    if (n > 0) {
        target[n] = 0;
        if (!strcmp(target, pty.pty.slavename))
            unlink("/tmp/simavr-uart0");
    }
    unlink(link_path);
    if (symlink(pty.pty.slavename, link_path) != 0)
        die("cannot make the --link");
    link_made = link_path;
    atexit(remove_link);
    signal(SIGINT, stop);
    signal(SIGTERM, stop);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                            uart_byte_in, NULL);

    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1),
                            servo_pin_changed, (void *)(intptr_t)9);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2),
                            servo_pin_changed, (void *)(intptr_t)10);
    drive_inputs(avr, 0, NULL);
    avr_cycle_timer_register_usec(avr, 5000, drive_inputs, NULL);
    width_us[joint_x.pin] = joint_x.min_us;
    width_us[joint_y.pin] = joint_y.min_us;
    printf("ready %s %s\n", pty.pty.slavename, link_path);

    double start = now_us();
    for (;;) {
        /* Run 0.5 ms of simulated time (a sleeping firmware gets there in a few steps),
         * then look at stdin and the wall clock. */
        avr_cycle_count_t until = avr->cycle + avr_usec_to_cycles(avr, 500);
        while (avr->cycle < until) {
            int state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed)
                die("the firmware stopped or crashed");
        }
        poll_stdin();
        if (speed > 0) {
            /* Never faster than speed x the wall clock, and after a stall (this process was
             * not scheduled) no sprint to catch up: bytes written together stay together. */
            double ahead = (double)avr_us(avr->cycle) / speed - (now_us() - start);
            if (ahead > 200)
                usleep((useconds_t)ahead);
            else if (ahead < -2000)
                start = now_us() - (double)avr_us(avr->cycle) / speed - 2000;
        }
    }
}
