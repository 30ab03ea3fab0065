/* Shared declarations of the eeec simavr harness (eeec-avr).
 *
 * The harness boots a firmware ELF as an ATmega2560 and plays the board's
 * hardware around it: the sonars of the thalamus board, or the motor driver
 * and wheel encoder of the motor board. It talks a line protocol on
 * stdin/stdout (README.md); every event carries the board time in µs
 * (CPU cycles / 16), never host time.
 */
#ifndef EEEC_HARNESS_H
#define EEEC_HARNESS_H

#include <stdint.h>

#include "sim_avr.h"
#include "sim_irq.h"

/* ---- output (eeec_avr.c) ---------------------------------------------- */

/* Writes one protocol line to stdout (a '\n' is added) and flushes it. */
void emit(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Diagnostics go to stderr, never stdout (stdout is the protocol). */
void warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Board time of `cycle` in µs (integer, truncated). */
uint64_t cycle_us(const avr_t *avr, avr_cycle_count_t cycle);
/* Seconds -> CPU cycles at the board clock, rounded. */
avr_cycle_count_t seconds_to_cycles(const avr_t *avr, double seconds);

/* ---- Arduino Mega pin numbers (mega_pins.c) --------------------------- */

#define MEGA_NUM_PINS 70

typedef struct mega_pin {
    char port;   /* 'A'..'L' */
    uint8_t bit; /* 0..7 */
} mega_pin_t;

/* Port and bit of Arduino Mega digital pin `pin`; NULL when out of range. */
const mega_pin_t *mega_pin(int pin);
/* External interrupt number (INTn) wired to `pin`, or -1. */
int mega_pin_int(int pin);

/* simavr's IRQ for the pin (raise it to drive an input). */
avr_irq_t *mega_pin_irq(avr_t *avr, int pin);
/* Level of the line on `pin`: what the MCU drives if the pin is an output
 * (DDR set), else `idle`, the level the board's pull resistor gives it. */
int mega_pin_level(avr_t *avr, int pin, int idle);
/* Drives input `pin` to `level` from outside, as a sensor's output would.
 * The level is also set as the port's "external" state, so that simavr does
 * not overwrite it with the internal pull-up level when the firmware writes
 * the port (that would be a spurious edge on an INT pin). */
void mega_drive_pin(avr_t *avr, int pin, int level);
/* Checks that pins.h's _PORT/_BIT of a signal match the Mega's pin `pin`.
 * Returns 0, or -1 after saying what disagrees. */
int mega_check_pin(const char *signal, int pin, char port, int bit);
/* Calls `cb(param)` after every write of the PORT or DDR register of `pin`'s
 * port (including PINx toggles), so levels can be re-read. */
typedef void (*reg_watch_cb)(avr_t *avr, void *param);
void mega_watch_port(avr_t *avr, int pin, reg_watch_cb cb, void *param);
/* Data-space addresses of the PORT, DDR and PIN registers of `pin`'s port.
 * Returns 0, or -1 for an unknown pin. */
int mega_port_regs(avr_t *avr, int pin, uint16_t *port, uint16_t *ddr, uint16_t *pinr);
/* Calls `cb(param)` after every write of the data-space register `addr`. */
void watch_register(avr_t *avr, uint16_t addr, reg_watch_cb cb, void *param);

/* ---- boards ------------------------------------------------------------ */

typedef struct board {
    const char *name;
    /* Hooks the pins after the firmware is loaded. Returns 0 or -1 (and
     * explains why on stderr). */
    int (*init)(avr_t *avr);
    /* Re-arms the board after an MCU reset (watchdog): simavr clears every
     * cycle timer and I/O register then. May be NULL. */
    void (*reset)(avr_t *avr);
    /* Prints the initial pin states (board time 0). */
    void (*report_initial)(avr_t *avr);
    /* Handles one command line split into words. Returns 1 when it knew the
     * command (it printed `err ...` itself if its arguments were bad), 0 when
     * the command is not one of this board's. */
    int (*command)(avr_t *avr, int argc, char **argv);
    /* Extra `key=value` words for the `stats` reply (may be NULL). */
    void (*stats)(char *buf, int size);
} board_t;

extern const board_t board_thalamus;
/* Delay from the trigger's falling edge to the echo's rising edge (µs). */
extern unsigned echo_delay_us;
extern const board_t board_motor;

#endif
