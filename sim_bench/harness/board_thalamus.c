/* The thalamus board's hardware: three HC-SR04 sonars (front, left, right).
 *
 * Each sensor watches its trigger line; after a trigger pulse it waits
 * `echo_delay_us` (the HC-SR04 sends its 40 kHz burst first) and then holds
 * its echo line high for the round trip 2*d/343 m/s of the distance it was
 * last fed. Fed `none`, it never raises the echo. A trigger that arrives while
 * a ping is still in flight is ignored, as the real module does.
 *
 * Pin numbers come from the firmware's own pin map (one source of truth).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include THALAMUS_PINS_H

#define SPEED_OF_SOUND_MPS 343.0
#define MIN_TRIGGER_US 5     /* the module needs ~10 µs; accept a little less */
#define MAX_DISTANCE_MM 100000

enum { NO_ECHO = -1 };

typedef struct sonar {
    const char *name;
    int trig_pin, echo_pin;
    char trig_port, echo_port; /* as pins.h states them, cross-checked */
    int trig_bit, echo_bit;
    int trig_level;
    avr_cycle_count_t trig_rise;
    int busy;             /* a ping is in flight (echo pending or high) */
    int32_t dist_mm;      /* fed distance, NO_ECHO for none */
    int32_t ping_mm;      /* distance of the ping in flight */
    avr_cycle_count_t echo_cycles;
    unsigned long triggers, echoes, silent, ignored;
    int warned_output;
} sonar_t;

#define SONAR(NAME, SIG) \
    {.name = NAME, .trig_pin = SONAR_##SIG##_TRIG_PIN, .echo_pin = SONAR_##SIG##_ECHO_PIN, \
     .trig_port = SONAR_##SIG##_TRIG_PORT, .trig_bit = SONAR_##SIG##_TRIG_BIT, \
     .echo_port = SONAR_##SIG##_ECHO_PORT, .echo_bit = SONAR_##SIG##_ECHO_BIT}
static sonar_t sonars[] = {SONAR("front", FRONT), SONAR("left", LEFT), SONAR("right", RIGHT)};
#define N_SONARS (int)(sizeof sonars / sizeof sonars[0])

static unsigned long long now_us(avr_t *avr)
{
    return (unsigned long long)cycle_us(avr, avr->cycle);
}

static avr_cycle_count_t echo_fall(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    sonar_t *s = param;
    mega_drive_pin(avr, s->echo_pin, 0);
    s->busy = 0;
    return 0;
}

static avr_cycle_count_t echo_rise(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    sonar_t *s = param;
    uint16_t ddr_addr = 0;
    const mega_pin_t *p = mega_pin(s->echo_pin);
    if (!s->warned_output && mega_port_regs(avr, s->echo_pin, NULL, &ddr_addr, NULL) == 0 &&
        ((avr->data[ddr_addr] >> p->bit) & 1)) {
        warn("%s echo pin %d is configured as an output; the echo cannot reach it", s->name,
             s->echo_pin);
        s->warned_output = 1;
    }
    mega_drive_pin(avr, s->echo_pin, 1);
    s->echoes++;
    emit("echo %s width_us=%llu mm=%ld t_us=%llu", s->name,
         (unsigned long long)cycle_us(avr, s->echo_cycles), (long)s->ping_mm, now_us(avr));
    avr_cycle_timer_register(avr, s->echo_cycles, echo_fall, s);
    return 0;
}

static void trigger_changed(avr_t *avr, void *param)
{
    sonar_t *s = param;
    int level = mega_pin_level(avr, s->trig_pin, 0);  /* HC-SR04: trigger pulled low */
    if (level == s->trig_level)
        return;
    s->trig_level = level;
    if (level) {
        s->trig_rise = avr->cycle;
        return;
    }
    unsigned long long width = cycle_us(avr, avr->cycle - s->trig_rise);
    s->triggers++;
    if (width < MIN_TRIGGER_US || s->busy) {
        s->ignored++;
        emit("trig %s width_us=%llu t_us=%llu ignored=%s", s->name, width, now_us(avr),
             s->busy ? "busy" : "short");
        return;
    }
    emit("trig %s width_us=%llu t_us=%llu", s->name, width, now_us(avr));
    if (s->dist_mm == NO_ECHO) {
        s->silent++;
        emit("noecho %s t_us=%llu", s->name, now_us(avr));
        return;
    }
    s->busy = 1;
    s->ping_mm = s->dist_mm;
    s->echo_cycles = seconds_to_cycles(avr, 2.0 * s->ping_mm / 1000.0 / SPEED_OF_SOUND_MPS);
    avr_cycle_timer_register(avr, seconds_to_cycles(avr, echo_delay_us / 1e6), echo_rise, s);
}

static int check_sonar(const sonar_t *s)
{
    char sig[32];
    snprintf(sig, sizeof sig, "thalamus %s TRIG", s->name);
    if (mega_check_pin(sig, s->trig_pin, s->trig_port, s->trig_bit))
        return -1;
    snprintf(sig, sizeof sig, "thalamus %s ECHO", s->name);
    if (mega_check_pin(sig, s->echo_pin, s->echo_port, s->echo_bit))
        return -1;
    if (mega_pin_int(s->echo_pin) < 0)
        warn("thalamus pins.h: %s echo pin %d is not an INT pin (2, 3, 18-21); simavr may "
             "never raise its pin-change interrupt", s->name, s->echo_pin);
    return 0;
}

static int thalamus_init(avr_t *avr)
{
    for (int i = 0; i < N_SONARS; i++) {
        sonar_t *s = &sonars[i];
        if (check_sonar(s))
            return -1;
        s->dist_mm = NO_ECHO;
        mega_drive_pin(avr, s->echo_pin, 0);
        mega_watch_port(avr, s->trig_pin, trigger_changed, s);
    }
    return 0;
}

static void thalamus_reset(avr_t *avr)
{
    for (int i = 0; i < N_SONARS; i++) {
        sonar_t *s = &sonars[i];
        s->busy = 0;
        s->trig_level = 0;
        mega_drive_pin(avr, s->echo_pin, 0);
    }
}

static void thalamus_report(avr_t *avr)
{
    for (int i = 0; i < N_SONARS; i++)
        emit("sonar %s trig_pin=%d echo_pin=%d dist=none t_us=%llu", sonars[i].name,
             sonars[i].trig_pin, sonars[i].echo_pin, now_us(avr));
}

static int thalamus_command(avr_t *avr, int argc, char **argv)
{
    if (strcmp(argv[0], "dist") != 0)
        return 0;
    if (argc != 3) {
        emit("err dist needs 2 arguments: dist <front|left|right> <mm|none>");
        return 1;
    }
    sonar_t *s = NULL;
    for (int i = 0; i < N_SONARS; i++)
        if (!strcmp(argv[1], sonars[i].name))
            s = &sonars[i];
    if (!s) {
        emit("err dist: unknown sensor '%s' (front, left or right)", argv[1]);
        return 1;
    }
    if (!strcmp(argv[2], "none")) {
        s->dist_mm = NO_ECHO;
        emit("ok dist %s none t_us=%llu", s->name, now_us(avr));
        return 1;
    }
    char *end = NULL;
    long mm = strtol(argv[2], &end, 10);
    if (end == argv[2] || *end || mm < 0 || mm > MAX_DISTANCE_MM) {
        emit("err dist: distance '%s' is not an integer 0..%d mm or 'none'", argv[2],
             MAX_DISTANCE_MM);
        return 1;
    }
    s->dist_mm = (int32_t)mm;
    emit("ok dist %s %ld t_us=%llu", s->name, mm, now_us(avr));
    return 1;
}

static void thalamus_stats(char *buf, int size)
{
    int n = 0;
    for (int i = 0; i < N_SONARS && n < size; i++)
        n += snprintf(buf + n, (size_t)(size - n), "%s%s_pings=%lu %s_echoes=%lu",
                      i ? " " : "", sonars[i].name, sonars[i].triggers, sonars[i].name,
                      sonars[i].echoes);
}

const board_t board_thalamus = {
    .name = "thalamus",
    .init = thalamus_init,
    .reset = thalamus_reset,
    .report_initial = thalamus_report,
    .command = thalamus_command,
    .stats = thalamus_stats,
};
