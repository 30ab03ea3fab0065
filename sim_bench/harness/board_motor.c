/* The motor board's hardware: a motor driver (PWM + direction inputs and an
 * active-high brake input) and a wheel encoder.
 *
 * The driver side reads what the MCU drives: the PWM duty comes from the
 * timer registers of the PWM pin (OCR against the TOP of the waveform mode,
 * for fast and phase-correct PWM alike, since simavr does not toggle the pin
 * in every mode), and falls back to the pin level when the compare output is
 * disconnected (analogWrite(0/255) or digitalWrite). Any write to a timer,
 * PORT or DDR register involved schedules a re-read 10 µs later, stamped with
 * the time of that first write.
 *
 * With FEAR_LED_PIN in pins.h (the fear indicator, a PWM LED) that pin's duty
 * is read the same way and reported as `fear duty=..` lines.
 *
 * The encoder side drives channel A with a square wave of the fed rate in
 * pulses per second (one pulse = one slot passing = one period = one rising
 * edge of A; a firmware counting RISING edges sees one tick per pulse, one
 * counting CHANGE sees two). With channel B in pins.h the pair is in
 * quadrature: a positive rate has A leading B (A != B just after each A edge:
 * forward for the firmware), a negative one B leading.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_timer.h"

#include "harness.h"
#include MOTOR_PINS_H

/* Level of the driver's brake input while the MCU does not drive it (pin an
 * input: reset, boot): pins.h may say the board pulls it up. */
#ifndef MOTOR_BRAKE_IDLE_LEVEL
#define MOTOR_BRAKE_IDLE_LEVEL 0
#endif

#ifndef ENCODER_B_PIN
#define ENCODER_B_PIN (-1)
#define ENCODER_B_PORT 'A'
#define ENCODER_B_BIT 0
#endif

/* A change is read this long after the first register write of a burst, so
 * that one update (COM bits, then OCR high and low byte, as analogWrite does)
 * is seen as one step, not as a glitch through a half-written state. Real
 * PWM takes new values at the next period boundary anyway (double-buffered
 * OCR), 50 µs at 20 kHz. */
#define SETTLE_CYCLES 160       /* 10 µs */
#define MAX_ENCODER_TPS 100000.0

typedef struct channel {
    avr_timer_t *timer;
    int comp;                   /* AVR_TIMER_COMPA.. */
} channel_t;

typedef struct pwm_out {
    int pin;
    channel_t ch[4];            /* timer channels wired to the pin */
    int n_ch;
} pwm_out_t;

#ifdef FEAR_LED_PIN
static pwm_out_t fear_out = {.pin = FEAR_LED_PIN};
static struct {
    int duty;                   /* last reported, -1: never */
    unsigned long changes;
} fear = {.duty = -1};
#endif

static struct {
    pwm_out_t out;              /* the motor PWM pin */
    int duty, dir, brake;       /* last reported */
    unsigned ocr, top;
    int pending;
    avr_cycle_count_t pending_since;
    unsigned long changes;
    /* encoder */
    double tps;
    double edge_cycles;         /* cycles between consecutive edges */
    double phase;               /* fractional cycle carry */
    double done;                /* 0..1: the part of the step (edge to edge) turned when it stopped */
    int sign;                   /* of the last rate that was not 0 */
    int quad_state;             /* 0..3: A,B = 00, 10, 11, 01 forward */
    int enc_a, enc_b;
    int has_b;
    unsigned long long pulses;  /* rising edges of A generated */
} m = {.out = {.pin = MOTOR_PWM_PIN}, .duty = -1, .dir = -1, .brake = -1};

static unsigned long long now_us(avr_t *avr)
{
    return (unsigned long long)cycle_us(avr, avr->cycle);
}

/* ---- driver side: PWM duty, direction, brake ------------------------------- */

static unsigned reg16(avr_t *avr, avr_io_addr_t lo, avr_io_addr_t hi)
{
    return avr->data[lo] | (hi ? (unsigned)avr->data[hi] << 8 : 0u);
}

/* TOP of the timer's waveform mode, or 0 when the mode is not a PWM mode;
 * *fast tells fast PWM from the phase-correct modes. */
static unsigned pwm_top(avr_t *avr, avr_timer_t *t, int *fast)
{
    int wgm = 0;
    for (int i = 0; i < 4; i++)
        if (t->wgm[i].reg)
            wgm |= avr_regbit_get(avr, t->wgm[i]) << i;
    unsigned ocra = reg16(avr, t->comp[AVR_TIMER_COMPA].r_ocr, t->comp[AVR_TIMER_COMPA].r_ocrh);
    unsigned icr = t->r_icr ? reg16(avr, t->r_icr, t->r_icrh) : 0;
    if (!t->wgm[3].reg) { /* 8-bit timer (0, 2): WGM2:0 */
        *fast = wgm == 3 || wgm == 7;
        switch (wgm) {
        case 1: case 3: return 0xFF;
        case 5: case 7: return ocra;
        default: return 0;
        }
    }
    *fast = (wgm >= 5 && wgm <= 7) || wgm == 14 || wgm == 15;
    switch (wgm) { /* 16-bit timer (1, 3, 4, 5): WGM3:0 */
    case 1: case 5: return 0xFF;
    case 2: case 6: return 0x1FF;
    case 3: case 7: return 0x3FF;
    case 8: case 10: case 14: return icr;
    case 9: case 11: case 15: return ocra;
    default: return 0;
    }
}

/* Duty in permille a PWM pin carries now; sets *ocr and *top (0 if digital). */
static int pwm_duty(avr_t *avr, const pwm_out_t *out, unsigned *ocr, unsigned *top)
{
    *ocr = *top = 0;
    uint16_t ddr_addr, pin_addr;
    const mega_pin_t *p = mega_pin(out->pin);
    mega_port_regs(avr, out->pin, NULL, &ddr_addr, &pin_addr);
    if (!((avr->data[ddr_addr] >> p->bit) & 1))
        return 0; /* not an output: the driver input is pulled low */
    for (int i = 0; i < out->n_ch; i++) {
        avr_timer_t *t = out->ch[i].timer;
        avr_timer_comp_t *c = &t->comp[out->ch[i].comp];
        unsigned com = avr_regbit_get(avr, c->com);
        if (!com)
            continue; /* compare output disconnected: PORT drives the pin */
        int fast = 0;
        unsigned tp = pwm_top(avr, t, &fast);
        int running = 0;
        for (int b = 0; b < 4; b++)
            if (t->cs[b].reg && avr_regbit_get(avr, t->cs[b]))
                running = 1;
        if (!tp || com == 1 || !running) /* toggle/CTC/stopped: whatever the pin shows */
            return ((avr->data[pin_addr] >> p->bit) & 1) ? 1000 : 0;
        unsigned v = reg16(avr, c->r_ocr, c->r_ocrh);
        *ocr = v;
        *top = tp;
        /* fast PWM: high from BOTTOM through the match, OCR+1 of TOP+1 counts;
         * phase correct: OCR of TOP up and down */
        unsigned num = fast ? v + 1 : v, den = fast ? tp + 1 : tp;
        int duty = num >= den ? 1000 : (int)((1000u * num + den / 2) / den);
        return com == 3 ? 1000 - duty : duty; /* COM=3: inverting */
    }
    return mega_pin_level(avr, out->pin, 0) ? 1000 : 0;
}

static avr_cycle_count_t settle(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    m.pending = 0;
    unsigned long long t = (unsigned long long)cycle_us(avr, m.pending_since);
    unsigned ocr, top;
#ifdef FEAR_LED_PIN
    int fduty = pwm_duty(avr, &fear_out, &ocr, &top);
    if (fduty != fear.duty) {
        fear.duty = fduty;
        fear.changes++;
        emit("fear duty=%d t_us=%llu ocr=%u top=%u", fduty, t, ocr, top);
    }
#endif
    int duty = pwm_duty(avr, &m.out, &ocr, &top);
    int dir = mega_pin_level(avr, MOTOR_DIR_PIN, 0);
    int brake = mega_pin_level(avr, MOTOR_BRAKE_PIN, MOTOR_BRAKE_IDLE_LEVEL);
    if (duty != m.duty || dir != m.dir) {
        m.duty = duty;
        m.ocr = ocr;
        m.top = top;
        m.changes++;
        emit("pwm duty=%d dir=%d t_us=%llu ocr=%u top=%u", duty, dir, t, ocr, top);
    }
    if (dir != m.dir) {
        m.dir = dir;
        emit("pin dir %d t_us=%llu", dir, t);
    }
    if (brake != m.brake) {
        m.brake = brake;
        emit("pin brake %d t_us=%llu", brake, t);
    }
    return 0;
}

static void outputs_touched(avr_t *avr, void *param)
{
    (void)param;
    if (m.pending)
        return;
    m.pending = 1;
    m.pending_since = avr->cycle;
    avr_cycle_timer_register(avr, SETTLE_CYCLES, settle, NULL);
}

static void watch_timer(avr_t *avr, avr_timer_t *t)
{
    avr_regbit_t rbs[] = {t->wgm[0], t->wgm[1], t->wgm[2], t->wgm[3],
                          t->cs[0], t->cs[1], t->cs[2], t->cs[3],
                          t->comp[0].com, t->comp[1].com, t->comp[2].com};
    uint16_t regs[sizeof rbs / sizeof rbs[0] + 2 * AVR_TIMER_COMP_COUNT + 2];
    int n = 0;
    for (size_t i = 0; i < sizeof rbs / sizeof rbs[0]; i++) {  /* control registers, once each */
        uint16_t a = rbs[i].reg;
        int dup = !a;
        for (int j = 0; j < n && !dup; j++)
            dup = regs[j] == a;
        if (!dup)
            regs[n++] = a;
    }
    for (int c = 0; c < AVR_TIMER_COMP_COUNT; c++) {
        if (t->comp[c].r_ocr)
            regs[n++] = t->comp[c].r_ocr;
        if (t->comp[c].r_ocrh)
            regs[n++] = t->comp[c].r_ocrh;
    }
    if (t->r_icr)
        regs[n++] = t->r_icr;
    if (t->r_icrh)
        regs[n++] = t->r_icrh;
    for (int i = 0; i < n; i++)
        watch_register(avr, regs[i], outputs_touched, NULL);
}

static int find_pwm_channels(avr_t *avr, pwm_out_t *out)
{
    uint16_t port_addr;
    const mega_pin_t *p = mega_pin(out->pin);
    mega_port_regs(avr, out->pin, &port_addr, NULL, NULL);
    for (avr_io_t *io = avr->io_port; io; io = io->next) {
        if (!io->kind || strcmp(io->kind, "timer") != 0)
            continue;
        avr_timer_t *t = (avr_timer_t *)io;
        int watched = 0;
        for (int c = 0; c < AVR_TIMER_COMP_COUNT; c++) {
            avr_regbit_t pin = t->comp[c].com_pin;
            if (!t->comp[c].r_ocr || pin.reg != port_addr || pin.bit != p->bit || out->n_ch >= 4)
                continue;
            out->ch[out->n_ch].timer = t;
            out->ch[out->n_ch].comp = c;
            out->n_ch++;
            if (!watched)
                watch_timer(avr, t);
            watched = 1;
        }
    }
    return out->n_ch;
}

/* ---- encoder side ----------------------------------------------------------- */

static void enc_drive(avr_t *avr)
{
    static const int A[4] = {0, 1, 1, 0}, B[4] = {0, 0, 1, 1};
    int a = A[m.quad_state], b = B[m.quad_state];
    if (a != m.enc_a) {
        m.enc_a = a;
        mega_drive_pin(avr, ENCODER_A_PIN, a);
        m.pulses += (unsigned)a;
    }
    if (m.has_b && b != m.enc_b) {
        m.enc_b = b;
        mega_drive_pin(avr, ENCODER_B_PIN, b);
    }
}

static avr_cycle_count_t enc_edge(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)param;
    if (m.tps == 0)
        return 0;
    if (m.has_b) /* quadrature: a quarter period per step */
        m.quad_state = (m.quad_state + (m.tps > 0 ? 1 : 3)) & 3;
    else         /* single channel: a half period per step, A = 0, 1, 0, ... */
        m.quad_state = m.quad_state == 0 ? 1 : 0;
    enc_drive(avr);
    m.phase += m.edge_cycles;
    avr_cycle_count_t step = (avr_cycle_count_t)m.phase;
    m.phase -= (double)step;
    return when + (step ? step : 1);
}

/* A new rate keeps the wheel where it is: the part of the current step (edge to edge) already
 * turned carries over, so that the next edge comes when the wheel has turned the rest of the
 * step at the new rate. (Restarting the step at each new rate pushed the next edge back every
 * time: the bench feeds a changing rate every 5 ms, and at a creeping start, where a step takes
 * longer than that, the encoder then stayed silent for as long as the speed kept changing.) */
static void enc_set(avr_t *avr, double tps)
{
    double done = m.done;
    avr_cycle_count_t left = avr_cycle_timer_status(avr, enc_edge, NULL); /* cycles left + 1, or 0 */
    if (left && m.tps != 0 && m.edge_cycles > 0) {
        done = 1.0 - (double)(left - 1) / m.edge_cycles;
        done = done < 0 ? 0 : done > 1 ? 1 : done;
    }
    m.tps = tps;
    avr_cycle_timer_cancel(avr, enc_edge, NULL);
    if (tps == 0) {
        m.done = done;
        return;
    }
    int sign = tps > 0 ? 1 : -1;
    if (m.has_b && m.sign && sign != m.sign)
        done = 1.0 - done; /* turning back: the last edge is the next one */
    m.sign = sign;
    m.done = done;
    /* 2 edges of A per pulse; with B, 4 quadrature steps per pulse */
    m.edge_cycles = (double)avr->frequency / fabs(tps) / (m.has_b ? 4.0 : 2.0);
    m.phase = (1.0 - done) * m.edge_cycles;
    avr_cycle_count_t step = (avr_cycle_count_t)m.phase;
    m.phase -= (double)step;
    avr_cycle_timer_register(avr, step ? step : 1, enc_edge, NULL);
}

/* ---- board ----------------------------------------------------------------- */

#define CHECK(SIG) mega_check_pin("motor " #SIG, SIG##_PIN, SIG##_PORT, SIG##_BIT)

static int motor_init(avr_t *avr)
{
    if (CHECK(MOTOR_PWM) || CHECK(MOTOR_DIR) || CHECK(MOTOR_BRAKE) || CHECK(ENCODER_A) ||
        (ENCODER_B_PIN >= 0 && CHECK(ENCODER_B)))
        return -1;
    if (mega_pin_int(ENCODER_A_PIN) < 0)
        warn("motor pins.h: encoder A pin %d is not an INT pin (2, 3, 18-21); simavr may never "
             "raise its pin-change interrupt", ENCODER_A_PIN);
    if (!find_pwm_channels(avr, &m.out))
        warn("motor pins.h: PWM pin %d has no timer output; only its digital level is seen",
             MOTOR_PWM_PIN);
    mega_watch_port(avr, MOTOR_PWM_PIN, outputs_touched, NULL);
#ifdef FEAR_LED_PIN
    if (CHECK(FEAR_LED))
        return -1;
    if (!find_pwm_channels(avr, &fear_out))
        warn("motor pins.h: fear LED pin %d has no timer output; only its digital level is seen",
             FEAR_LED_PIN);
    mega_watch_port(avr, FEAR_LED_PIN, outputs_touched, NULL);
#endif
    mega_watch_port(avr, MOTOR_DIR_PIN, outputs_touched, NULL);
    mega_watch_port(avr, MOTOR_BRAKE_PIN, outputs_touched, NULL);
    m.has_b = ENCODER_B_PIN >= 0;
    mega_drive_pin(avr, ENCODER_A_PIN, 0);
    if (m.has_b)
        mega_drive_pin(avr, ENCODER_B_PIN, 0);
    return 0;
}

static void motor_reset(avr_t *avr)
{
    /* the MCU's registers are zero again: report that, and keep the wheel
     * turning (the encoder is not reset with the MCU). Our timers are gone. */
    m.pending = 0;
    outputs_touched(avr, NULL);
    if (m.tps != 0)
        enc_set(avr, m.tps);
}

static void motor_report(avr_t *avr)
{
    unsigned ocr, top;
#ifdef FEAR_LED_PIN
    unsigned focr, ftop;
    fear.duty = pwm_duty(avr, &fear_out, &focr, &ftop);
    const int fear_pin = FEAR_LED_PIN;
#else
    const int fear_pin = -1;
#endif
    m.duty = pwm_duty(avr, &m.out, &ocr, &top);
    m.dir = mega_pin_level(avr, MOTOR_DIR_PIN, 0);
    m.brake = mega_pin_level(avr, MOTOR_BRAKE_PIN, MOTOR_BRAKE_IDLE_LEVEL);
    emit("motor pwm_pin=%d dir_pin=%d brake_pin=%d enc_pin=%d enc_b_pin=%d pwm_timers=%d fear_pin=%d",
         MOTOR_PWM_PIN, MOTOR_DIR_PIN, MOTOR_BRAKE_PIN, ENCODER_A_PIN, ENCODER_B_PIN, m.out.n_ch, fear_pin);
#ifdef FEAR_LED_PIN
    emit("fear duty=%d t_us=%llu ocr=%u top=%u", fear.duty, now_us(avr), focr, ftop);
#endif
    emit("pwm duty=%d dir=%d t_us=%llu ocr=%u top=%u", m.duty, m.dir, now_us(avr), ocr, top);
    emit("pin dir %d t_us=%llu", m.dir, now_us(avr));
    emit("pin brake %d t_us=%llu", m.brake, now_us(avr));
}

static int motor_command(avr_t *avr, int argc, char **argv)
{
    if (strcmp(argv[0], "enc") != 0)
        return 0;
    if (argc != 2) {
        emit("err enc needs 1 argument: enc <pulses_per_s>");
        return 1;
    }
    char *end = NULL;
    double tps = strtod(argv[1], &end);
    if (end == argv[1] || *end || !isfinite(tps) || fabs(tps) > MAX_ENCODER_TPS) {
        emit("err enc: rate '%s' is not a number of pulses/s within +-%g", argv[1],
             MAX_ENCODER_TPS);
        return 1;
    }
    if (tps < 0 && !m.has_b)
        tps = -tps; /* one channel cannot show the direction */
    enc_set(avr, tps);
    emit("ok enc %g t_us=%llu", tps, now_us(avr));
    return 1;
}

static void motor_stats(char *buf, int size)
{
#ifdef FEAR_LED_PIN
    snprintf(buf, (size_t)size, "pwm_changes=%lu enc_pulses=%llu fear_changes=%lu", m.changes, m.pulses,
             fear.changes);
#else
    snprintf(buf, (size_t)size, "pwm_changes=%lu enc_pulses=%llu", m.changes, m.pulses);
#endif
}

const board_t board_motor = {
    .name = "motor",
    .init = motor_init,
    .reset = motor_reset,
    .report_initial = motor_report,
    .command = motor_command,
    .stats = motor_stats,
};
