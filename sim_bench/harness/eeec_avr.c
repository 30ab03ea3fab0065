/* eeec-avr: boots an eeec firmware ELF in simavr as an Arduino Mega 2560
 * (ATmega2560, 16 MHz), paced to the wall clock, with UART0 on a pty and the
 * board's hardware (sonars or motor driver + encoder) emulated around it.
 *
 *   eeec-avr --board thalamus|motor [--speed X] [--pace-us N]
 *            [--echo-delay-us N] firmware.elf
 *   eeec-avr --pinmap            (prints the Mega pin table and exits)
 *
 * The line protocol on stdin/stdout is described in README.md. stdout carries
 * nothing but that protocol: everything simavr or its parts print goes to
 * stderr.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_timer.h"
#include "avr_uart.h"
#include "uart_pty.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_time.h"

#include "harness.h"

#define F_CPU_HZ 16000000u
/* If the emulation falls this far behind the wall clock (a loaded host), it
 * stops trying to catch up: the board clock is re-based rather than run fast
 * in a burst, which would distort everything timed against the host. */
#define MAX_LAG_NS 100000000LL

static FILE *proto;               /* the real stdout: protocol lines only */
static volatile sig_atomic_t quit_signal;
static const char *quit_reason;
static const board_t *board;
static avr_t *avr;
static uart_pty_t pty;
static void (*core_reset)(avr_t *);
static int held;                  /* --hold: the MCU waits for `start` */

/* ---- output ------------------------------------------------------------- */

void emit(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(proto, fmt, ap);
    va_end(ap);
    fputc('\n', proto);
    if (fflush(proto) != 0 && !quit_reason)
        quit_reason = "stdout-closed";
}

void warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("eeec-avr: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

uint64_t cycle_us(const avr_t *a, avr_cycle_count_t cycle)
{
    return (uint64_t)((unsigned __int128)cycle * 1000000u / a->frequency);
}

avr_cycle_count_t seconds_to_cycles(const avr_t *a, double seconds)
{
    double c = seconds * (double)a->frequency + 0.5;
    return c < 1 ? 1 : (avr_cycle_count_t)c;
}

static void stderr_logger(avr_t *a, const int level, const char *fmt, va_list ap)
{
    (void)a;
    if (level <= LOG_WARNING)
        vfprintf(stderr, fmt, ap);
}

/* ---- wall-clock pacing ---------------------------------------------------- */

static struct {
    double speed;             /* board seconds per wall second; 0 = unpaced */
    avr_cycle_count_t period; /* cycles between pacing checks */
    avr_cycle_count_t base_cycle;
    int64_t base_wall_ns;
    int64_t start_wall_ns;
    uint64_t sleeps, sleep_ns, rebases;
    int64_t max_lag_ns;       /* worst lag behind the wall clock seen */
    int stdin_open;
} pace = {.speed = 1.0, .stdin_open = 1};

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void handle_line(char *line);

static void read_stdin(void)
{
    static char buf[4096];
    static size_t len;
    for (;;) {
        ssize_t r = read(STDIN_FILENO, buf + len, sizeof buf - 1 - len);
        if (r == 0) {
            pace.stdin_open = 0;
            if (!quit_reason)
                quit_reason = "eof";
            return;
        }
        if (r < 0) {
            if (errno == EINTR)
                continue;
            if (errno != EAGAIN && errno != EWOULDBLOCK) {
                pace.stdin_open = 0;
                if (!quit_reason)
                    quit_reason = "stdin-error";
            }
            return;
        }
        len += (size_t)r;
        buf[len] = 0;
        char *start = buf, *nl;
        while ((nl = memchr(start, '\n', len - (size_t)(start - buf)))) {
            *nl = 0;
            handle_line(start);
            start = nl + 1;
        }
        len -= (size_t)(start - buf);
        memmove(buf, start, len);
        if (len == sizeof buf - 1) { /* a line longer than the buffer */
            emit("err line too long (more than %zu bytes)", sizeof buf - 2);
            len = 0;
        }
    }
}

/* Waits up to `timeout_ns` for stdin (or a signal). Returns 1 if it woke up
 * early because input arrived (handled here), 0 otherwise. */
static int wait_stdin(int64_t timeout_ns)
{
    struct pollfd pfd = {.fd = STDIN_FILENO, .events = POLLIN};
    struct timespec ts = {.tv_sec = timeout_ns / 1000000000LL,
                          .tv_nsec = timeout_ns % 1000000000LL};
    int n = ppoll(&pfd, pace.stdin_open ? 1 : 0, &ts, NULL);
    if (n > 0 && (pfd.revents & (POLLIN | POLLHUP | POLLERR))) {
        read_stdin();
        return 1;
    }
    return 0;
}

static void pace_rebase(void)
{
    pace.base_cycle = avr->cycle;
    pace.base_wall_ns = mono_ns();
}

static avr_cycle_count_t pace_timer(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)param;
    while (!quit_reason && !quit_signal) {
        int64_t now = mono_ns();
        if (pace.speed <= 0) {                 /* unpaced: only look at stdin */
            wait_stdin(0);
            break;
        }
        double board_ns = (double)(a->cycle - pace.base_cycle) * 1e9 /
                          (double)a->frequency / pace.speed;
        int64_t ahead = (int64_t)board_ns - (now - pace.base_wall_ns);
        if (ahead <= 0) {
            if (-ahead > pace.max_lag_ns)
                pace.max_lag_ns = -ahead;
            if (-ahead > MAX_LAG_NS) {
                pace.rebases++;
                pace_rebase();
            }
            wait_stdin(0);
            break;
        }
        /* sleep in poll(): wakes at once for a command, otherwise at the
         * moment the wall clock catches up with the board */
        pace.sleeps++;
        if (!wait_stdin(ahead))
            pace.sleep_ns += (uint64_t)ahead;
        else
            pace.sleep_ns += (uint64_t)(mono_ns() - now);
    }
    return when + pace.period;
}

/* ---- commands ------------------------------------------------------------- */

static void emit_stats(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    char extra[256] = "";
    if (board->stats)
        board->stats(extra, sizeof extra);
    int64_t wall = mono_ns() - pace.start_wall_ns;
    emit("stats t_us=%llu wall_us=%lld speed=%g sleeps=%llu sleep_us=%llu "
         "rebases=%llu max_lag_us=%lld cpu_user_us=%lld cpu_sys_us=%lld%s%s",
         (unsigned long long)cycle_us(avr, avr->cycle), (long long)(wall / 1000),
         pace.speed, (unsigned long long)pace.sleeps,
         (unsigned long long)(pace.sleep_ns / 1000), (unsigned long long)pace.rebases,
         (long long)(pace.max_lag_ns / 1000),
         (long long)ru.ru_utime.tv_sec * 1000000 + ru.ru_utime.tv_usec,
         (long long)ru.ru_stime.tv_sec * 1000000 + ru.ru_stime.tv_usec,
         extra[0] ? " " : "", extra);
}

static void handle_line(char *line)
{
    char *argv[16];
    int argc = 0;
    char *save = NULL;
    for (char *w = strtok_r(line, " \t\r", &save); w && argc < 16;
         w = strtok_r(NULL, " \t\r", &save))
        argv[argc++] = w;
    if (argc == 0 || argv[0][0] == '#')
        return;
    if (!strcmp(argv[0], "quit")) {
        quit_reason = "quit";
    } else if (!strcmp(argv[0], "start")) {
        if (held) {
            held = 0;
            emit("ok start t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
        } else {
            emit("err start: the board is already running");
        }
    } else if (!strcmp(argv[0], "stats")) {
        emit_stats();
    } else if (!strcmp(argv[0], "time")) {
        emit("time t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
    } else if (!board->command(avr, argc, argv)) {
        emit("err unknown command '%s' for board %s (try: %s)", argv[0], board->name,
             board == &board_thalamus ? "dist, stats, time, quit" : "enc, stats, time, quit");
    }
}

/* ---- set-up ----------------------------------------------------------------- */

static void on_signal(int sig)
{
    quit_signal = sig;
}

/* ---- optional UART trace: one line per burst of bytes ------------------------
 * A burst ends after 1 ms without a byte. `t_us` is when its first byte entered
 * (rx: the AVR UART's receive FIFO, from the host; tx: left the AVR's UART),
 * `end_us` the last one; for rx `ready_us` is when the firmware can have read
 * the last byte (simavr delivers received bytes at the baud rate). Lets tests
 * relate the firmware's reactions to the moment a command reached it, in
 * board time. */
#define UART_BURST_GAP_US 1000

typedef struct uart_burst {
    const char *dir;
    unsigned long bytes;
    avr_cycle_count_t first, last;
    avr_cycle_count_t ready;  /* rx: when the last byte can be read */
} uart_burst_t;

static uart_burst_t burst_rx = {.dir = "rx"}, burst_tx = {.dir = "tx"};
static avr_uart_t *uart0;

static avr_uart_t *find_uart(avr_t *a, char name)
{
    for (avr_io_t *io = a->io_port; io; io = io->next)
        if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == name)
            return (avr_uart_t *)io;
    return NULL;
}

static avr_cycle_count_t uart_burst_end(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)when;
    uart_burst_t *b = param;
    if (b == &burst_rx)
        emit("uart rx bytes=%lu t_us=%llu end_us=%llu ready_us=%llu", b->bytes,
             (unsigned long long)cycle_us(a, b->first), (unsigned long long)cycle_us(a, b->last),
             (unsigned long long)cycle_us(a, b->ready));
    else
        emit("uart tx bytes=%lu t_us=%llu end_us=%llu", b->bytes,
             (unsigned long long)cycle_us(a, b->first), (unsigned long long)cycle_us(a, b->last));
    b->bytes = 0;
    return 0;
}

static void uart_byte(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    uart_burst_t *b = param;
    if (!b->bytes)
        b->first = b->ready = avr->cycle;
    b->last = avr->cycle;
    b->bytes++;
    /* simavr hands the UART a whole burst at once and lets the firmware read
     * it at the baud rate: one byte time after the other */
    if (b->ready < avr->cycle)
        b->ready = avr->cycle;
    b->ready += uart0 ? uart0->cycles_per_byte : 0;
    avr_cycle_timer_register(avr, avr_usec_to_cycles(avr, UART_BURST_GAP_US), uart_burst_end, b);
}

/* simavr emulates a low-level INTn (the reset default, ISC=00) by polling
 * the pin every single cycle while it is low, and the poll never checks the
 * mode again: a low INT pin from before attachInterrupt() (an echo line, an
 * encoder at rest) would slow the whole emulation down ~10x for good. Edge
 * modes, which the eeec firmware uses, are unaffected; a low-level INT then
 * behaves like a falling edge. */
static void no_level_polling(avr_t *a)
{
    for (uint8_t i = 0; i < 8; i++)
        avr_extint_set_strict_lvl_trig(a, i, 0);
}

static avr_cycle_count_t no_level_polling_timer(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    no_level_polling(a);
    return 0;
}

static void board_reset(avr_t *a)
{
    /* a watchdog reset clears every cycle timer: put ours back */
    if (core_reset)
        core_reset(a);
    avr_cycle_timer_register(a, pace.period, pace_timer, NULL);
    burst_rx.bytes = burst_tx.bytes = 0; /* their end timers are gone */
    /* the extint module re-enables its polling in its own reset, which runs
     * after this hook: switch it off again on the first cycle */
    avr_cycle_timer_register(a, 1, no_level_polling_timer, NULL);
    if (board && board->reset)
        board->reset(a);
    emit("reset t_us=%llu", (unsigned long long)cycle_us(a, a->cycle));
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    /* the pacing timer does all the waiting, for SLEEP as for busy loops */
    (void)a;
    (void)how_long;
}

static void usage(FILE *f)
{
    fputs("usage: eeec-avr --board thalamus|motor [--speed X] [--pace-us N]\n"
          "                [--echo-delay-us N] [--trace-uart] [--hold] firmware.elf\n"
          "       eeec-avr --pinmap\n", f);
}

static int print_pinmap(void)
{
    for (int pin = 0; pin < MEGA_NUM_PINS; pin++) {
        const mega_pin_t *p = mega_pin(pin);
        printf("%d P%c%d int=%d\n", pin, p->port, p->bit, mega_pin_int(pin));
    }
    return 0;
}

unsigned echo_delay_us = 450; /* used by board_thalamus.c */

int main(int argc, char **argv)
{
    const char *elf = NULL, *board_name = NULL;
    unsigned pace_us = 1000;
    int trace_uart = 0, hold = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *next = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--pinmap"))
            return print_pinmap();
        if (!strcmp(a, "--trace-uart")) {
            trace_uart = 1;
            continue;
        }
        if (!strcmp(a, "--hold")) {
            hold = 1;
            continue;
        }
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if ((!strcmp(a, "--board") || !strcmp(a, "--speed") || !strcmp(a, "--pace-us") ||
             !strcmp(a, "--echo-delay-us")) && !next) {
            fprintf(stderr, "eeec-avr: %s needs a value\n", a);
            return 64;
        }
        char *end = NULL;
        if (!strcmp(a, "--board")) {
            board_name = argv[++i];
        } else if (!strcmp(a, "--speed")) {
            pace.speed = strtod(argv[++i], &end);
            if (*end || pace.speed < 0) {
                fprintf(stderr, "eeec-avr: --speed must be a number >= 0 (0 = unpaced), got '%s'\n", argv[i]);
                return 64;
            }
        } else if (!strcmp(a, "--pace-us")) {
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 10 || v > 100000) {
                fprintf(stderr, "eeec-avr: --pace-us must be 10..100000, got '%s'\n", argv[i]);
                return 64;
            }
            pace_us = (unsigned)v;
        } else if (!strcmp(a, "--echo-delay-us")) {
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 0 || v > 100000) {
                fprintf(stderr, "eeec-avr: --echo-delay-us must be 0..100000, got '%s'\n", argv[i]);
                return 64;
            }
            echo_delay_us = (unsigned)v;
        } else if (a[0] == '-') {
            fprintf(stderr, "eeec-avr: unknown option '%s'\n", a);
            usage(stderr);
            return 64;
        } else if (!elf) {
            elf = a;
        } else {
            fprintf(stderr, "eeec-avr: more than one firmware given ('%s', '%s')\n", elf, a);
            return 64;
        }
    }
    if (!board_name || !elf) {
        usage(stderr);
        return 64;
    }
    if (!strcmp(board_name, "thalamus"))
        board = &board_thalamus;
    else if (!strcmp(board_name, "motor"))
        board = &board_motor;
    else {
        fprintf(stderr, "eeec-avr: --board must be thalamus or motor, got '%s'\n", board_name);
        return 64;
    }

    /* keep the real stdout for the protocol; send fd 1 (printf in simavr and
     * its parts) to stderr */
    int out_fd = dup(STDOUT_FILENO);
    proto = out_fd >= 0 ? fdopen(out_fd, "w") : NULL;
    if (!proto || dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
        perror("eeec-avr: stdout");
        return 70;
    }
    setvbuf(stdout, NULL, _IOLBF, 0);
    avr_global_logger_set(stderr_logger);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (access(elf, R_OK) != 0 || elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "eeec-avr: cannot load firmware '%s': %s\n", elf,
                access(elf, R_OK) != 0 ? strerror(errno) : "not an AVR ELF");
        return 66;
    }
    avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        fprintf(stderr, "eeec-avr: simavr has no atmega2560 core\n");
        return 70;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU_HZ;  /* an Arduino ELF carries no .mmcu section */
    avr->log = LOG_WARNING;
    avr->sleep = no_sleep;

    /* UART0 <-> pty. We hold the slave end open ourselves: with no slave
     * open, the pty master reports EIO/HUP and uart_pty's thread would feed
     * garbage into the UART; data sent before a client opens simply waits in
     * the pty buffer, as it would in a USB-serial adapter. */
    uart_pty_init(avr, &pty);
    uart_pty_connect(&pty, '0');
    fflush(stdout);
    for (char u = '0'; u <= '3'; u++) {
        /* POLL_SLEEP usleep()s whenever the firmware polls a UART status
         * register: that would stall the emulation behind the pacing's back */
        uint32_t flags = 0;
        if (avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(u), &flags) == 0) {
            flags &= ~(uint32_t)AVR_UART_FLAG_POLL_SLEEP;
            avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(u), &flags);
        }
    }
    if (!pty.pty.slavename[0]) {
        fprintf(stderr, "eeec-avr: could not create the UART pty\n");
        return 71;
    }
    int slave_fd = open(pty.pty.slavename, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (slave_fd < 0) {
        fprintf(stderr, "eeec-avr: cannot open %s: %s\n", pty.pty.slavename, strerror(errno));
        return 71;
    }
    struct termios tio;
    if (tcgetattr(slave_fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(slave_fd, TCSANOW, &tio);
    }

    no_level_polling(avr);
    uart0 = find_uart(avr, '0');
    if (trace_uart) {
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                                uart_byte, &burst_rx);
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                                uart_byte, &burst_tx);
    }
    if (board->init(avr) != 0)
        return 65;
    core_reset = avr->reset;
    avr->reset = board_reset;

    fcntl(STDIN_FILENO, F_SETFL, fcntl(STDIN_FILENO, F_GETFL) | O_NONBLOCK);
    pace.period = avr_usec_to_cycles(avr, pace_us);
    avr_cycle_timer_register(avr, pace.period, pace_timer, NULL);

    emit("ready pty=%s board=%s f_cpu=%u speed=%g held=%d", pty.pty.slavename, board->name,
         avr->frequency, pace.speed, hold);
    board->report_initial(avr);
    /* --hold: commands (dist, enc...) are taken, but the MCU stays in reset
     * until `start`, so a client can open the pty and miss nothing */
    held = hold;
    while (held && !quit_reason && !quit_signal)
        wait_stdin(1000000000LL);
    pace.start_wall_ns = mono_ns();
    pace_rebase();

    int state = cpu_Running;
    while (!quit_reason && !quit_signal) {
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed)
            break;
    }
    const char *reason = quit_signal ? "signal" : quit_reason ? quit_reason
                         : state == cpu_Crashed ? "crashed" : "done";
    emit("bye t_us=%llu reason=%s pc=0x%05x", (unsigned long long)cycle_us(avr, avr->cycle),
         reason, (unsigned)avr->pc);
    /* no uart_pty_stop(): its thread join can hang; exiting closes the pty */
    fflush(proto);
    _exit(state == cpu_Crashed ? 2 : 0);
}
