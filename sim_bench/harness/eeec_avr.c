/* eeec-avr: boots an eeec firmware ELF in simavr as an Arduino Mega 2560
 * (ATmega2560, 16 MHz), paced to the wall clock, with UART0 on a pty and the
 * board's hardware (sonars or motor driver + encoder) emulated around it.
 * With --lockstep there is no pty and no wall clock: the MCU runs only inside
 * `run` commands, and UART0 bytes travel over the line protocol (rx/tx).
 *
 *   eeec-avr --board thalamus|motor [--speed X] [--pace-us N]
 *            [--echo-delay-us N] [--bootloader FILE.hex [--reset-on-open]] firmware.elf
 *   eeec-avr --board thalamus|motor --lockstep [--echo-delay-us N]
 *            [--bootloader FILE.hex] firmware.elf
 *   eeec-avr --pinmap            (prints the Mega pin table and exits)
 *
 * --bootloader loads an Intel HEX boot loader (the stock Mega 2560 one:
 * stk500v2, 8 KB at 0x3E000) into the boot section next to the ELF and makes
 * every reset start there (BOOTRST). --reset-on-open models the USB-serial
 * chip's DTR auto-reset: the first open of the pty resets the MCU (EXTRF).
 *
 * The line protocol on stdin/stdout is described in README.md. stdout carries
 * nothing but that protocol: everything simavr or its parts print goes to
 * stderr.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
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
static uart_pty_t pty1;            /* paced: UART1, the link between the boards */
static void (*core_reset)(avr_t *);
static int held;                  /* --hold: the MCU waits for `start` */
static int lockstep;              /* --lockstep: virtual time, UART over stdio */
static int cpu_state = cpu_Running;

/* --bootloader / --reset-on-open (see the boot loader and DTR sections) */
static avr_flashaddr_t boot_start;      /* byte address of the boot loader; 0 = none */
static int boot_watch;                  /* in the boot loader since the last reset */
static avr_cycle_count_t last_reset_cycle;
static const char *next_reset_cause;    /* set by an external reset; else it is the watchdog */
static int ext_reset_pending;           /* an external reset to do between two instructions */
static int ext_reset_ack;               /* ... asked for by the `reset` command: answer it */
static unsigned long long resets, ext_resets, app_entries;
static int bridge;                      /* --reset-on-open: UART0 <-> pty by the harness itself */

static void tx_flush(void);
static void bridge_service(void);
static int bridge_pollfd(struct pollfd *pfd);
static void external_reset(void);
static int in_app(void);
static void app_entered(void);

/* ---- output ------------------------------------------------------------- */

static void proto_flush(void)
{
    if (fflush(proto) != 0 && !quit_reason)
        quit_reason = "stdout-closed";
}

void emit(const char *fmt, ...)
{
    /* lockstep: UART output waiting for its `tx` line goes out first, so the
     * lines stay in board-time order; and lines are only flushed at the end
     * of a command (one write per `run`), the client reads them then */
    if (lockstep)
        tx_flush();
    va_list ap;
    va_start(ap, fmt);
    vfprintf(proto, fmt, ap);
    va_end(ap);
    fputc('\n', proto);
    if (!lockstep)
        proto_flush();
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
    /* with --reset-on-open the pty master is watched too: host bytes wake
     * the harness at once, as they wake simavr's uart_pty thread otherwise */
    struct pollfd pfd[2] = {{.fd = STDIN_FILENO, .events = POLLIN}, {.fd = -1}};
    int bridged = bridge && bridge_pollfd(&pfd[1]);
    struct timespec ts = {.tv_sec = timeout_ns / 1000000000LL,
                          .tv_nsec = timeout_ns % 1000000000LL};
    if (!pace.stdin_open)
        pfd[0].fd = -1;      /* poll() ignores negative fds */
    int n = ppoll(pfd, bridged ? 2 : 1, &ts, NULL);
    int woke = 0;
    if (n > 0 && (pfd[0].revents & (POLLIN | POLLHUP | POLLERR))) {
        read_stdin();
        woke = 1;
    }
    if (n > 0 && bridged && pfd[1].revents) {
        bridge_service();
        woke = 1;
    }
    return woke;
}

static void pace_rebase(void)
{
    pace.base_cycle = avr->cycle;
    pace.base_wall_ns = mono_ns();
}

static avr_cycle_count_t pace_timer(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)param;
    if (bridge)
        bridge_service();  /* the pty: opens, closes, bytes both ways */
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

static void lockstep_stats(char *buf, int size);
static void bridge_stats(char *buf, int size);
static void cmd_rx(int argc, char **argv);
static void cmd_hang(void);
static void cmd_ddr(int argc, char **argv);
static void cmd_rx1(int argc, char **argv);
static void cmd_run(int argc, char **argv);

static void emit_stats(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    char extra[256] = "";
    if (board->stats)
        board->stats(extra, sizeof extra);
    char ls[512] = "";
    if (lockstep)
        lockstep_stats(ls, sizeof ls);
    else if (bridge)
        bridge_stats(ls, sizeof ls);
    size_t l = strlen(ls);
    snprintf(ls + l, sizeof ls - l, " resets=%llu ext_resets=%llu app_entries=%llu", resets,
             ext_resets, app_entries);
    int64_t wall = mono_ns() - pace.start_wall_ns;
    emit("stats t_us=%llu wall_us=%lld speed=%g sleeps=%llu sleep_us=%llu "
         "rebases=%llu max_lag_us=%lld cpu_user_us=%lld cpu_sys_us=%lld%s%s%s",
         (unsigned long long)cycle_us(avr, avr->cycle), (long long)(wall / 1000),
         pace.speed, (unsigned long long)pace.sleeps,
         (unsigned long long)(pace.sleep_ns / 1000), (unsigned long long)pace.rebases,
         (long long)(pace.max_lag_ns / 1000),
         (long long)ru.ru_utime.tv_sec * 1000000 + ru.ru_utime.tv_usec,
         (long long)ru.ru_stime.tv_sec * 1000000 + ru.ru_stime.tv_usec,
         ls, extra[0] ? " " : "", extra);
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
    } else if (!strcmp(argv[0], "reset")) {
        /* an external reset (the RESET pin, EXTRF): at once between runs in
         * lockstep; paced, before the next instruction (answered then) */
        if (held) {
            emit("err reset: the MCU is held in reset (send start)");
        } else if (lockstep) {
            external_reset();
            emit("ok reset t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
        } else {
            ext_reset_pending = ext_reset_ack = 1;
        }
    } else if (!strcmp(argv[0], "hang")) {
        cmd_hang();
    } else if (!strcmp(argv[0], "ddr")) {
        cmd_ddr(argc, argv);
    } else if (!strcmp(argv[0], "stats")) {
        emit_stats();
    } else if (!strcmp(argv[0], "time")) {
        emit("time t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
    } else if (lockstep && !strcmp(argv[0], "rx")) {
        cmd_rx(argc, argv);
    } else if (lockstep && !strcmp(argv[0], "rx1")) {
        cmd_rx1(argc, argv);
    } else if (lockstep && !strcmp(argv[0], "run")) {
        cmd_run(argc, argv);
    } else if (!board->command(avr, argc, argv)) {
        emit("err unknown command '%s' for board %s (try: %s%s)", argv[0], board->name,
             board == &board_thalamus ? "dist, hang, reset, stats, time, quit" : "enc, hang, reset, stats, time, quit",
             lockstep ? ", rx, rx1, run" : "");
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

/* ---- lockstep: virtual time, UART0 over the line protocol ----------------------
 * The MCU runs only inside `run`, and stdin is not read during a run, so what a
 * run does depends on the commands sent before it and on nothing else.
 *
 * UART0 input is fed the way simavr's uart_pty feeds it: the UART raises XON
 * while its (64-byte) input FIFO has room (the firmware read it empty, or
 * polled its status with it empty) and XOFF when it is full; bytes are pushed
 * while XON holds, the rest wait here for the next XON. simavr then hands each
 * byte to the firmware one byte time after the other (the baud rate). */
#define TX_LINE_MAX 1024        /* bytes per `tx` line: 2 KiB of hex */
#define RX_LINE_MAX 2000        /* bytes per `rx` line (stdin lines < 4 KiB) */

typedef struct rx_queue {
    uint8_t *buf;
    size_t len, head, cap;      /* queued bytes are buf[head..len) */
    int xon;
    avr_irq_t *input;           /* the UART's UART_IRQ_INPUT */
    unsigned long long queued, pushed;
} rx_queue_t;

typedef struct tx_line {
    const char *name;           /* the line's first word: tx (UART0) or tx1 (UART1) */
    avr_uart_t *uart;
    uint8_t buf[TX_LINE_MAX];
    size_t n;
    avr_cycle_count_t first, last;
    unsigned long long bytes, lines;
} tx_line_t;

/* UART0 (the host link: rx/tx lines) and, in lockstep, UART1 (the link
 * between the boards: rx1/tx1 lines; the client carries one board's tx1 to
 * the other's rx1) */
static rx_queue_t lrx, lrx1;
static tx_line_t ltx = {.name = "tx"}, ltx1 = {.name = "tx1"};

/* simavr may run this many cycles of instructions in one go while no cycle
 * timer is due and no interrupt pending (its default, 1, processes the timers
 * after every instruction): the same emulation, ~30 % faster. The run's guard
 * timer bounds it. avr_reset() sets it back to 1. */
#define RUN_CYCLE_LIMIT 1000000u

static unsigned long long runs;
static unsigned long long asleep_cycles; /* board cycles the MCU spent asleep (skipped by simavr) */
static int in_run;
static avr_cycle_count_t run_target;

static void rx_push_queue(rx_queue_t *q)
{
    /* a push can raise XOFF (FIFO full) re-entrantly: that ends the loop */
    while (q->xon && q->head < q->len) {
        q->pushed++;
        avr_raise_irq(q->input, q->buf[q->head++]);
    }
    if (q->head == q->len)
        q->head = q->len = 0;
}

static void rx_push(void) { rx_push_queue(&lrx); }

static void rx_xon(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    rx_queue_t *q = param;
    q->xon = 1;
    rx_push_queue(q);
}

static void rx_xoff(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    rx_queue_t *q = param;
    if (value)
        q->xon = 0;
}

static void tx_flush_line(tx_line_t *t)
{
    if (!t->n)
        return;
    static const char hex[] = "0123456789abcdef";
    char line[2 * TX_LINE_MAX + 1];
    for (size_t i = 0; i < t->n; i++) {
        line[2 * i] = hex[t->buf[i] >> 4];
        line[2 * i + 1] = hex[t->buf[i] & 15];
    }
    line[2 * t->n] = 0;
    t->n = 0;
    t->lines++;
    fprintf(proto, "%s %s t_us=%llu end_us=%llu\n", t->name, line,
            (unsigned long long)cycle_us(avr, t->first), (unsigned long long)cycle_us(avr, t->last));
}

static void tx_flush(void)
{
    /* the burst that started first goes out first */
    tx_line_t *a = &ltx, *b = &ltx1;
    if (a->n && b->n && b->first < a->first) {
        a = &ltx1;
        b = &ltx;
    }
    tx_flush_line(a);
    tx_flush_line(b);
}

static void tx_byte(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    tx_line_t *t = param;
    /* one line per burst: the UART idle for more than a byte time (no byte
     * for two byte times) starts a new line */
    avr_cycle_count_t gap = 2 * (t->uart && t->uart->cycles_per_byte ? t->uart->cycles_per_byte : 1600);
    if (t->n && (t->n == TX_LINE_MAX || avr->cycle - t->last > gap))
        tx_flush_line(t);
    if (!t->n)
        t->first = avr->cycle;
    t->last = avr->cycle;
    t->buf[t->n++] = (uint8_t)value;
    t->bytes++;
}

static int hexval(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

static void cmd_rx_queue(rx_queue_t *q, const char *word, int argc, char **argv)
{
    size_t n = 0;
    for (int i = 1; i < argc; i++) {
        size_t l = strlen(argv[i]);
        for (size_t j = 0; j < l; j++)
            if (hexval((unsigned char)argv[i][j]) < 0) {
                emit("err %s: '%s' is not hex (%s <hex bytes>)", word, argv[i], word);
                return;
            }
        if (l % 2) {
            emit("err %s: '%s' has an odd number of hex digits", word, argv[i]);
            return;
        }
        n += l / 2;
    }
    if (n == 0) {
        emit("err %s needs hex bytes: %s <hex>", word, word);
        return;
    }
    if (q->len + n > q->cap) {
        if (q->head) { /* reclaim what was pushed already */
            memmove(q->buf, q->buf + q->head, q->len - q->head);
            q->len -= q->head;
            q->head = 0;
        }
        if (q->len + n > q->cap) {
            size_t cap = q->cap ? q->cap : 4096;
            while (cap < q->len + n)
                cap *= 2;
            uint8_t *b = realloc(q->buf, cap);
            if (!b) {
                emit("err %s: out of memory", word);
                return;
            }
            q->buf = b;
            q->cap = cap;
        }
    }
    for (int i = 1; i < argc; i++)
        for (const char *h = argv[i]; h[0]; h += 2)
            q->buf[q->len++] = (uint8_t)(hexval((unsigned char)h[0]) << 4 | hexval((unsigned char)h[1]));
    q->queued += n;
    /* silent on success (a byte on a wire has no ack); into the UART now if
     * it has room, i.e. at the start of the next run */
    rx_push_queue(q);
}

static void cmd_rx(int argc, char **argv) { cmd_rx_queue(&lrx, "rx", argc, argv); }
static void cmd_rx1(int argc, char **argv) { cmd_rx_queue(&lrx1, "rx1", argc, argv); }


static avr_cycle_count_t run_guard(avr_t *a, avr_cycle_count_t when, void *param)
{
    /* nothing to do: its only job is to stop a sleeping MCU's time jump at
     * the end of the run */
    (void)a;
    (void)when;
    (void)param;
    return 0;
}

/* Runs the MCU until avr->cycle >= target. A run boundary does not change the
 * emulation: while the CPU executes, the guard timer costs nothing but its
 * check; a sleeping CPU whose next timer lies beyond the target is simply
 * advanced to the target (the next run then sleeps on from there), as one
 * long sleep would have done. */
static void run_to(avr_cycle_count_t target)
{
    if (avr->cycle >= target)
        return;
    in_run = 1;
    run_target = target;
    avr_cycle_timer_register(avr, target - avr->cycle, run_guard, NULL);
    avr->run_cycle_limit = boot_watch ? 1 : RUN_CYCLE_LIMIT;
    while (avr->cycle < target && !quit_signal) {
        if (avr->state == cpu_Sleeping) {
            avr_cycle_timer_slot_p t = avr->cycle_timers.timer;
            if (t && t->timer == run_guard && (!t->next || t->next->when > target)) {
                asleep_cycles += target - avr->cycle;
                avr->cycle = target;
                break;
            }
        }
        int st = avr_run(avr);
        if (boot_watch && in_app())
            app_entered();
        if (st == cpu_Done || st == cpu_Crashed) {
            cpu_state = st;
            if (!quit_reason)
                quit_reason = st == cpu_Crashed ? "crashed" : "done";
            break;
        }
    }
    avr_cycle_timer_cancel(avr, run_guard, NULL);
    in_run = 0;
}

static void cmd_run(int argc, char **argv)
{
    char *end = NULL;
    unsigned long long t = argc == 2 ? strtoull(argv[1], &end, 10) : 0;
    if (argc != 2 || end == argv[1] || *end || argv[1][0] == '-') {
        emit("err run needs 1 argument: run <t_us> (board time to run to, integer us)");
    } else if (cpu_state == cpu_Done || cpu_state == cpu_Crashed) {
        emit("err run: the MCU has stopped (%s)", cpu_state == cpu_Crashed ? "crashed" : "done");
    } else {
        /* first cycle whose board time (truncated us) is >= t */
        unsigned __int128 c = ((unsigned __int128)t * avr->frequency + 999999u) / 1000000u;
        run_to((avr_cycle_count_t)c);
        runs++;
    }
    /* every `run` is answered by exactly one `at`, even a refused one */
    emit("at t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
    tx_flush();
    proto_flush();
}

static void lockstep_stats(char *buf, int size)
{
    snprintf(buf, (size_t)size,
             " lockstep=1 runs=%llu uart_rx_queued=%llu uart_rx_in=%llu uart_rx_waiting=%llu"
             " uart_tx=%llu uart_tx_lines=%llu uart1_rx_queued=%llu uart1_rx_in=%llu"
             " uart1_rx_waiting=%llu uart1_tx=%llu asleep_us=%llu",
             runs, lrx.queued, lrx.pushed, (unsigned long long)(lrx.len - lrx.head), ltx.bytes,
             ltx.lines, lrx1.queued, lrx1.pushed, (unsigned long long)(lrx1.len - lrx1.head),
             ltx1.bytes, (unsigned long long)cycle_us(avr, asleep_cycles));
}

/* A UART's IRQs: bytes out to `on_tx(param)`, the receiver's flow control to
 * rx_xon / rx_xoff, bytes in through q->input (UART0: lockstep and the
 * reset-on-open bridge; UART1: lockstep). */
static int uart_hook_queue(char name, rx_queue_t *q, void (*on_tx)(struct avr_irq_t *, uint32_t, void *),
                           void *param)
{
    uint32_t irq = AVR_IOCTL_UART_GETIRQ(name);
    q->input = avr_io_getirq(avr, irq, UART_IRQ_INPUT);
    avr_irq_t *out = avr_io_getirq(avr, irq, UART_IRQ_OUTPUT);
    avr_irq_t *xon = avr_io_getirq(avr, irq, UART_IRQ_OUT_XON);
    avr_irq_t *xoff = avr_io_getirq(avr, irq, UART_IRQ_OUT_XOFF);
    if (!q->input || !out || !xon || !xoff) {
        fprintf(stderr, "eeec-avr: the MCU has no UART%c\n", name);
        return -1;
    }
    avr_irq_register_notify(out, on_tx, param);
    avr_irq_register_notify(xon, rx_xon, q);
    avr_irq_register_notify(xoff, rx_xoff, q);
    return 0;
}

static int uart_hook(void (*on_tx)(struct avr_irq_t *, uint32_t, void *))
{
    return uart_hook_queue('0', &lrx, on_tx, &ltx);
}

static int lockstep_uart_init(void)
{
    if (uart_hook(tx_byte) != 0 || uart_hook_queue('1', &lrx1, tx_byte, &ltx1) != 0)
        return -1;
    ltx.uart = find_uart(avr, '0');
    ltx1.uart = find_uart(avr, '1');
    return 0;
}

/* Lockstep main loop: commands only; the MCU runs inside `run`. */
static void lockstep_loop(void)
{
    struct pollfd pfd = {.fd = STDIN_FILENO, .events = POLLIN};
    while (!quit_reason && !quit_signal) {
        proto_flush();
        int n = ppoll(&pfd, 1, NULL, NULL);
        if (n < 0 && errno != EINTR) {
            quit_reason = "stdin-error";
            break;
        }
        if (n > 0)
            read_stdin();
    }
}

/* ---- --reset-on-open: UART0 <-> pty by the harness, and the DTR auto-reset ----
 * On an Arduino Mega the USB-serial chip's DTR line is wired to RESET through
 * a 100 nF capacitor: opening the port asserts DTR and resets the MCU. A pty
 * has no modem lines, but its master end tells whether any process has the
 * slave open: poll() reports POLLHUP on the master while nobody does, and
 * stops the moment somebody opens it (Linux sets and clears TTY_OTHER_CLOSED
 * on the master at the slave's last close and first open). So here the
 * harness does NOT hold the slave open (simavr's uart_pty must, it spins on
 * EIO otherwise); it moves the bytes itself in the simulation thread, at every
 * pacing period, with the lockstep mode's XON/XOFF feeding (lrx, rx_push):
 *
 *  - master POLLHUP -> no HUP: `port open`, then an external reset (EXTRF);
 *  - no HUP -> POLLHUP: `port close` (no reset: DTR released, as on the board);
 *  - while nobody has the port open, what the firmware sends is dropped (a
 *    real board's bytes go nowhere then; a pty would keep them for the next
 *    opener).
 * A close and a re-open within one pacing period (1 ms) are not seen. */
#define BRIDGE_RX_MAX 4096      /* host bytes queued here before the pty is left to fill */
#define BRIDGE_TX_MAX 65536     /* firmware bytes waiting for the host to read */

static struct {
    int master;
    char slavename[64];
    int open;                   /* a client has the slave open */
    uint8_t tx[BRIDGE_TX_MAX];
    size_t tx_len;
    unsigned long long opens, closes, rx, tx_bytes, tx_dropped;
} br = {.master = -1};

static void bridge_tx_byte(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (!br.open || br.tx_len == sizeof br.tx) {
        br.tx_dropped++;
        return;
    }
    br.tx[br.tx_len++] = (uint8_t)value;
    br.tx_bytes++;
}

/* The master's pollfd for wait_stdin(): POLLIN while a client has the port
 * open and there is room for its bytes (POLLHUP would wake the poll at once,
 * for ever: the open is looked for at every pacing period instead). */
static int bridge_pollfd(struct pollfd *pfd)
{
    if (!br.open || lrx.len - lrx.head >= BRIDGE_RX_MAX)
        return 0;
    pfd->fd = br.master;
    pfd->events = POLLIN;
    return 1;
}

static void bridge_read(void)
{
    uint8_t buf[1024];
    while (lrx.len - lrx.head < BRIDGE_RX_MAX) {
        ssize_t r = read(br.master, buf, sizeof buf);
        if (r <= 0)             /* EAGAIN, or EIO once the last opener has gone */
            break;
        if (lrx.len + (size_t)r > lrx.cap) {
            if (lrx.head) {
                memmove(lrx.buf, lrx.buf + lrx.head, lrx.len - lrx.head);
                lrx.len -= lrx.head;
                lrx.head = 0;
            }
            if (lrx.len + (size_t)r > lrx.cap) {
                size_t cap = lrx.cap ? lrx.cap * 2 : 2 * BRIDGE_RX_MAX;
                uint8_t *b = realloc(lrx.buf, cap);
                if (!b)
                    break;
                lrx.buf = b;
                lrx.cap = cap;
            }
        }
        memcpy(lrx.buf + lrx.len, buf, (size_t)r);
        lrx.len += (size_t)r;
        lrx.queued += (unsigned long long)r;
        br.rx += (unsigned long long)r;
    }
    rx_push();
}

static void bridge_service(void)
{
    struct pollfd p = {.fd = br.master, .events = POLLIN};
    if (poll(&p, 1, 0) < 0)
        return;
    int hup = (p.revents & POLLHUP) != 0;
    if (!hup && !br.open) {
        /* RESET is low from now on: what the new client writes waits for the
         * boot loader (or firmware) to enable the receiver after the reset,
         * it must not reach the UART of the program about to be reset */
        lrx.xon = 0;
    }
    if (p.revents & POLLIN)     /* what a closing client wrote last is still there */
        bridge_read();
    if (hup && br.open) {
        br.open = 0;
        br.closes++;
        br.tx_len = 0;
        emit("port close t_us=%llu closes=%llu", (unsigned long long)cycle_us(avr, avr->cycle),
             br.closes);
    } else if (!hup && !br.open) {
        br.open = 1;
        br.opens++;
        br.tx_len = 0;
        emit("port open t_us=%llu opens=%llu", (unsigned long long)cycle_us(avr, avr->cycle),
             br.opens);
        ext_reset_pending = 1;  /* DTR asserted: RESET pulled low */
    }
    if (br.open && br.tx_len) {
        ssize_t w = write(br.master, br.tx, br.tx_len);
        if (w > 0) {
            memmove(br.tx, br.tx + w, br.tx_len - (size_t)w);
            br.tx_len -= (size_t)w;
        }
    }
}

static void bridge_stats(char *buf, int size)
{
    snprintf(buf, (size_t)size,
             " reset_on_open=1 port_open=%d port_opens=%llu port_closes=%llu uart_rx=%llu"
             " uart_rx_waiting=%llu uart_tx=%llu uart_tx_dropped=%llu",
             br.open, br.opens, br.closes, br.rx, (unsigned long long)(lrx.len - lrx.head),
             br.tx_bytes, br.tx_dropped);
}

static int bridge_init(void)
{
    int slave = -1;
    if (openpty(&br.master, &slave, br.slavename, NULL, NULL) < 0) {
        fprintf(stderr, "eeec-avr: cannot create a pty: %s\n", strerror(errno));
        return -1;
    }
    /* raw on both ends; the slave's settings stay with the pty after this
     * close, so a client that opens it sees no echo before it sets its own */
    struct termios tio;
    if (tcgetattr(slave, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(slave, TCSANOW, &tio);
    }
    if (tcgetattr(br.master, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(br.master, TCSANOW, &tio);
    }
    close(slave);               /* nobody has the port open: the master reports POLLHUP */
    fcntl(br.master, F_SETFL, fcntl(br.master, F_GETFL) | O_NONBLOCK);
    fcntl(br.master, F_SETFD, FD_CLOEXEC);
    return uart_hook(bridge_tx_byte);
}

/* ---- external reset and the boot loader ----------------------------------------
 * An external reset (RESET pin: the DTR model, the `reset` command) is done
 * between two instructions, never inside a cycle timer (avr_reset() empties
 * the timer pool the timers are run from). avr_reset() clears MCUSR with the
 * other I/O registers; the reset flag is set after it, as the watchdog sets
 * WDRF in its own reset. */
static void external_reset(void)
{
    ext_reset_pending = 0;
    next_reset_cause = "external";
    ext_resets++;
    avr_reset(avr);             /* board_reset() prints the `reset` line */
    avr_regbit_set(avr, avr->reset_flags.extrf);
    if (ext_reset_ack) {
        ext_reset_ack = 0;
        emit("ok reset t_us=%llu", (unsigned long long)cycle_us(avr, avr->cycle));
    }
}

/* With --bootloader every reset starts in the boot section; the first
 * instruction below it that is not erased flash is the boot loader handing
 * over to the application (the stk500v2 one jumps to 0x0000). Checked after
 * every avr_run() while boot_watch is set, i.e. one compare per instruction
 * during the window. Erased flash (0xFFFF words) is not the application: the
 * CPU runs through it into the boot loader again, as on the chip (the stock
 * boot loader's watchdog-reset shortcut, `app_start()`, is an EICALL with
 * the EIND = 1 of its own start-up code: it lands at 0x20000). */
static int erased_seen;

static int in_app(void)
{
    if (avr->pc >= boot_start)
        return 0;
    if ((avr->flash[avr->pc] & avr->flash[avr->pc + 1]) != 0xff)
        return 1;
    if (!erased_seen) {
        erased_seen = 1;
        emit("erased t_us=%llu pc=0x%05x", (unsigned long long)cycle_us(avr, avr->cycle),
             (unsigned)avr->pc);
    }
    return 0;
}

static void app_entered(void)
{
    boot_watch = 0;
    app_entries++;
    emit("app t_us=%llu boot_us=%llu pc=0x%05x entries=%llu",
         (unsigned long long)cycle_us(avr, avr->cycle),
         (unsigned long long)(cycle_us(avr, avr->cycle) - cycle_us(avr, last_reset_cycle)),
         (unsigned)avr->pc, app_entries);
    if (lockstep)
        avr->run_cycle_limit = RUN_CYCLE_LIMIT;
}

static int hexbyte(const char *h)
{
    int a = hexval((unsigned char)h[0]), b = a < 0 ? -1 : hexval((unsigned char)h[1]);
    return b < 0 ? -1 : a << 4 | b;
}

/* Loads an Intel HEX boot loader into the boot section. The boot section
 * start (where BOOTRST makes every reset begin) is the file's start address
 * record (type 3 or 5) if it has one, else its lowest address; it must be
 * one of the ATmega2560's BOOTSZ sizes (8, 4, 2 or 1 KB at the top of the
 * flash) and hold every byte of the file. Returns 0, -1 for a bad file or
 * -2 for one that cannot be read (said why). */
static int load_bootloader(avr_t *a, const char *path, avr_flashaddr_t *start)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "eeec-avr: cannot read boot loader '%s': %s\n", path, strerror(errno));
        return -2;
    }
    uint32_t size = a->flashend + 1, base = 0, lo = UINT32_MAX, hi = 0, entry = UINT32_MAX;
    uint8_t *img = malloc(size);
    memset(img, 0xff, size);
    char line[600];
    int lineno = 0, eof = 0, err = 0;
    while (!eof && !err && fgets(line, sizeof line, f)) {
        lineno++;
        size_t n = strcspn(line, "\r\n");
        line[n] = 0;
        if (n == 0)
            continue;
        uint8_t rec[256 + 5];
        size_t nb = (n - 1) / 2;
        if (line[0] != ':' || n % 2 == 0 || nb < 5 || nb > sizeof rec) {
            err = 1;
            break;
        }
        uint8_t sum = 0;
        for (size_t i = 0; i < nb; i++) {
            int v = hexbyte(line + 1 + 2 * i);
            if (v < 0) {
                err = 1;
                break;
            }
            rec[i] = (uint8_t)v;
            sum += (uint8_t)v;
        }
        if (err || sum != 0 || rec[0] + 5u != nb) {
            err = 1;
            break;
        }
        uint32_t off = (uint32_t)rec[1] << 8 | rec[2];
        const uint8_t *d = rec + 4;
        switch (rec[3]) {
        case 0:
            if (base + off + rec[0] > size) {
                fprintf(stderr, "eeec-avr: %s:%d: data at 0x%05x is beyond the flash (%u bytes)\n",
                        path, lineno, base + off, size);
                err = 2;
                break;
            }
            memcpy(img + base + off, d, rec[0]);
            if (rec[0] && base + off < lo)
                lo = base + off;
            if (base + off + rec[0] > hi)
                hi = base + off + rec[0];
            break;
        case 1: eof = 1; break;
        case 2: base = ((uint32_t)d[0] << 8 | d[1]) << 4; break;
        case 3: entry = (((uint32_t)d[0] << 8 | d[1]) << 4) + ((uint32_t)d[2] << 8 | d[3]); break;
        case 4: base = ((uint32_t)d[0] << 8 | d[1]) << 16; break;
        case 5: entry = (uint32_t)d[0] << 24 | (uint32_t)d[1] << 16 | (uint32_t)d[2] << 8 | d[3]; break;
        default: err = 1;
        }
    }
    fclose(f);
    if (err == 1)
        fprintf(stderr, "eeec-avr: %s:%d: not an Intel HEX record (or a bad checksum)\n", path, lineno);
    if (!err && lo == UINT32_MAX) {
        fprintf(stderr, "eeec-avr: boot loader '%s' holds no data\n", path);
        err = 2;
    }
    uint32_t s = entry != UINT32_MAX ? entry : lo;
    if (!err) {
        int ok = 0;
        for (uint32_t kb = 8; kb >= 1; kb /= 2)
            ok |= s == size - kb * 1024;
        if (!ok || lo < s || hi > size) {
            fprintf(stderr, "eeec-avr: boot loader '%s' starts at 0x%05x (data 0x%05x-0x%05x): a boot "
                    "section starts 8, 4, 2 or 1 KB below the end of the flash (0x%05x, 0x%05x, "
                    "0x%05x, 0x%05x) and holds all of it\n", path, s, lo, hi, size - 8192,
                    size - 4096, size - 2048, size - 1024);
            err = 2;
        }
    }
    if (!err) {
        memcpy(a->flash + s, img + s, size - s);
        *start = s;
    }
    free(img);
    return err ? -1 : 0;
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

/* ---- `hang`: the main loop stuck, as a bug or a corrupted stack would leave it --
 * The CPU is sent to a one-instruction loop (`rjmp .-2`) written into an
 * erased word of the flash; the stack, the I/O registers and the interrupt
 * flag stay as they are, so the timers (the PWM among them) and the ISRs go on
 * while the sketch's loop() and its wdt_reset() never run again. Only the
 * watchdog gets the board out of it; the reset puts the flash word back. */
static avr_flashaddr_t hang_addr;   /* byte address of the loop word; 0 = none */
static int hang_pending;            /* paced: `hang` asked for, done between two instructions */

static void hang_undo(avr_t *a)
{
    if (!hang_addr)
        return;
    a->flash[hang_addr] = a->flash[hang_addr + 1] = 0xff;
    hang_addr = 0;
}

static void do_hang(void)
{
    hang_pending = 0;
    avr_flashaddr_t top = boot_start ? boot_start : avr->flashend + 1;
    avr_flashaddr_t at = 0;
    for (avr_flashaddr_t x = top - 2; x >= 2 && !at; x -= 2)
        if (avr->flash[x] == 0xff && avr->flash[x + 1] == 0xff)
            at = x;
    if (!at) {
        emit("err hang: no erased flash word for the loop");
        return;
    }
    avr_flashaddr_t was = avr->pc;
    hang_undo(avr);
    hang_addr = at;
    avr->flash[at] = 0xff;      /* rjmp .-2 = 0xcfff, little-endian */
    avr->flash[at + 1] = 0xcf;
    avr->pc = at;
    emit("ok hang t_us=%llu pc=0x%05x was=0x%05x", (unsigned long long)cycle_us(avr, avr->cycle),
         (unsigned)at, (unsigned)was);
}

static void cmd_hang(void)
{
    /* lockstep: at once, between runs; paced: commands are read inside a cycle timer, after
     * which simavr writes the PC of the next instruction: do it between two instructions */
    if (lockstep)
        do_hang();
    else
        hang_pending = 1;
}

/* `ddr <pin>...`: whether each Arduino pin is an output now (its DDR bit) and
 * the PORT bit (the level it drives, or the pull-up if an input). Lets a test
 * see that the outputs float through reset and the boot loader. */
static void cmd_ddr(int argc, char **argv)
{
    if (argc < 2) {
        emit("err ddr needs pin numbers: ddr <pin>...");
        return;
    }
    char out[512];
    size_t n = 0;
    for (int i = 1; i < argc; i++) {
        char *end = NULL;
        long pin = strtol(argv[i], &end, 10);
        uint16_t port = 0, ddr = 0;
        const mega_pin_t *mp = end != argv[i] && !*end ? mega_pin((int)pin) : NULL;
        if (!mp || mega_port_regs(avr, (int)pin, &port, &ddr, NULL) != 0) {
            emit("err ddr: '%s' is not an Arduino Mega pin (0..%d)", argv[i], MEGA_NUM_PINS - 1);
            return;
        }
        n += (size_t)snprintf(out + n, sizeof out - n, " %ld=%d%d", pin, (avr->data[ddr] >> mp->bit) & 1,
                              (avr->data[port] >> mp->bit) & 1);
        if (n >= sizeof out)
            break;
    }
    emit("ok ddr%s t_us=%llu", out, (unsigned long long)cycle_us(avr, avr->cycle));
}

static void board_reset(avr_t *a)
{
    hang_undo(a);
    /* a watchdog reset clears every cycle timer: put ours back */
    if (core_reset)
        core_reset(a);
    last_reset_cycle = a->cycle;
    boot_watch = boot_start != 0;   /* BOOTRST: avr_reset() set pc = reset_pc */
    erased_seen = 0;
    /* the UART's FIFO is cleared and its receiver off: hold the queued
     * bytes until the firmware enables it again (XON) */
    if (lockstep || bridge)
        lrx.xon = 0;
    lrx1.xon = 0;
    if (lockstep) {
        if (in_run && a->cycle < run_target)
            avr_cycle_timer_register(a, run_target - a->cycle, run_guard, NULL);
        /* one instruction per avr_run() while in the boot loader, so the
         * hand-over to the application is stamped exactly */
        a->run_cycle_limit = boot_watch ? 1 : RUN_CYCLE_LIMIT;
    } else {
        avr_cycle_timer_register(a, pace.period, pace_timer, NULL);
    }
    burst_rx.bytes = burst_tx.bytes = 0; /* their end timers are gone */
    /* the extint module re-enables its polling in its own reset, which runs
     * after this hook: switch it off again on the first cycle */
    avr_cycle_timer_register(a, 1, no_level_polling_timer, NULL);
    if (board && board->reset)
        board->reset(a);
    const char *cause = next_reset_cause ? next_reset_cause : "watchdog";
    next_reset_cause = NULL;
    emit("reset t_us=%llu cause=%s resets=%llu", (unsigned long long)cycle_us(a, a->cycle), cause,
         ++resets);
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    /* the pacing timer does all the waiting, for SLEEP as for busy loops; simavr has
     * skipped these cycles (counted for `stats`) */
    (void)a;
    asleep_cycles += how_long;
}

static void usage(FILE *f)
{
    fputs("usage: eeec-avr --board thalamus|motor [--speed X] [--pace-us N]\n"
          "                [--echo-delay-us N] [--trace-uart] [--hold]\n"
          "                [--bootloader FILE.hex [--reset-on-open]] firmware.elf\n"
          "       eeec-avr --board thalamus|motor --lockstep [--echo-delay-us N]\n"
          "                [--trace-uart] [--bootloader FILE.hex] firmware.elf\n"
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
    const char *elf = NULL, *board_name = NULL, *boot_hex = NULL;
    unsigned pace_us = 1000;
    int trace_uart = 0, hold = 0;
    const char *pacing_opt = NULL;  /* --speed / --pace-us, if given */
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
        if (!strcmp(a, "--lockstep")) {
            lockstep = 1;
            continue;
        }
        if (!strcmp(a, "--reset-on-open")) {
            bridge = 1;
            continue;
        }
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if ((!strcmp(a, "--board") || !strcmp(a, "--speed") || !strcmp(a, "--pace-us") ||
             !strcmp(a, "--echo-delay-us") || !strcmp(a, "--bootloader")) && !next) {
            fprintf(stderr, "eeec-avr: %s needs a value\n", a);
            return 64;
        }
        char *end = NULL;
        if (!strcmp(a, "--board")) {
            board_name = argv[++i];
        } else if (!strcmp(a, "--bootloader")) {
            boot_hex = argv[++i];
        } else if (!strcmp(a, "--speed")) {
            pacing_opt = a;
            pace.speed = strtod(argv[++i], &end);
            if (*end || pace.speed < 0) {
                fprintf(stderr, "eeec-avr: --speed must be a number >= 0 (0 = unpaced), got '%s'\n", argv[i]);
                return 64;
            }
        } else if (!strcmp(a, "--pace-us")) {
            pacing_opt = a;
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
    if (lockstep && hold) {
        fprintf(stderr, "eeec-avr: --hold cannot be used with --lockstep: in lockstep mode the MCU "
                        "only runs inside `run` commands anyway, and there is no pty to open\n");
        return 64;
    }
    if (lockstep && pacing_opt) {
        fprintf(stderr, "eeec-avr: %s cannot be used with --lockstep: lockstep mode has no wall-clock "
                        "pacing (the client's `run` commands set the pace)\n", pacing_opt);
        return 64;
    }
    if (bridge && lockstep) {
        fprintf(stderr, "eeec-avr: --reset-on-open cannot be used with --lockstep: it resets the MCU "
                        "when a client opens the pty, and lockstep mode has no pty (send `reset`)\n");
        return 64;
    }
    if (bridge && hold) {
        fprintf(stderr, "eeec-avr: --reset-on-open cannot be used with --hold: opening the port "
                        "resets the board anyway, nothing of its boot output can be missed\n");
        return 64;
    }
    if (lockstep)
        pace.speed = 0;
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
    if (boot_hex) {
        int r = load_bootloader(avr, boot_hex, &boot_start);
        if (r != 0)
            return r == -2 ? 66 : 65;
        if (fw.flashbase + fw.flashsize > boot_start) {
            fprintf(stderr, "eeec-avr: firmware '%s' (flash 0x%05x-0x%05x) overlaps the boot loader "
                    "at 0x%05x\n", elf, fw.flashbase, fw.flashbase + fw.flashsize, boot_start);
            return 65;
        }
        /* BOOTRST programmed: every reset, power-on included, starts there
         * (avr_init() has already reset the core to 0: move it) */
        avr->reset_pc = boot_start;
        avr->pc = boot_start;
        avr->codeend = avr->flashend;
        boot_watch = 1;
        last_reset_cycle = 0;
    }
    avr->log = LOG_WARNING;
    avr->sleep = no_sleep;

    /* UART0 <-> pty. We hold the slave end open ourselves: with no slave
     * open, the pty master reports EIO/HUP and uart_pty's thread would feed
     * garbage into the UART; data sent before a client opens simply waits in
     * the pty buffer, as it would in a USB-serial adapter.
     * Lockstep: UART0 <-> the rx/tx lines of the protocol, no pty, no thread.
     * --reset-on-open: the harness's own pty bridge, slave not held (above). */
    if (lockstep) {
        if (lockstep_uart_init() != 0)
            return 70;
    } else if (bridge) {
        if (bridge_init() != 0)
            return 71;
    } else {
        uart_pty_init(avr, &pty);
        uart_pty_connect(&pty, '0');
        fflush(stdout);
    }
    if (!lockstep) {
        /* UART1 (the link to the other board) on a pty of its own, held open as UART0's */
        uart_pty_init(avr, &pty1);
        uart_pty_connect(&pty1, '1');
        fflush(stdout);
        int fd1 = pty1.pty.slavename[0] ? open(pty1.pty.slavename, O_RDWR | O_NOCTTY | O_NONBLOCK) : -1;
        if (fd1 < 0) {
            fprintf(stderr, "eeec-avr: could not create the UART1 pty\n");
            return 71;
        }
        struct termios tio1;
        if (tcgetattr(fd1, &tio1) == 0) {
            cfmakeraw(&tio1);
            tcsetattr(fd1, TCSANOW, &tio1);
        }
    }
    for (char u = '0'; u <= '3'; u++) {
        /* POLL_SLEEP usleep()s whenever the firmware polls a UART status
         * register: that would stall the emulation behind the pacing's back */
        uint32_t flags = 0;
        if (avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(u), &flags) == 0) {
            flags &= ~(uint32_t)AVR_UART_FLAG_POLL_SLEEP;
            if (lockstep || bridge) /* no copy of the UART output as log lines on stderr */
                flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
            avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(u), &flags);
        }
    }
    if (!lockstep && !bridge) {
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
    char boot_desc[16] = "none";
    if (boot_start)
        snprintf(boot_desc, sizeof boot_desc, "0x%05x", (unsigned)boot_start);
    if (lockstep) {
        /* lines go out in one write per command, not one per line */
        static char obuf[1 << 16];
        setvbuf(proto, obuf, _IOFBF, sizeof obuf);
        emit("ready pty=none lockstep=1 board=%s f_cpu=%u speed=0 held=0 bootloader=%s",
             board->name, avr->frequency, boot_desc);
        board->report_initial(avr);
        pace.start_wall_ns = mono_ns();
        lockstep_loop();
        const char *reason = quit_signal ? "signal" : quit_reason ? quit_reason : "done";
        emit("bye t_us=%llu reason=%s pc=0x%05x", (unsigned long long)cycle_us(avr, avr->cycle),
             reason, (unsigned)avr->pc);
        fflush(proto);
        _exit(cpu_state == cpu_Crashed ? 2 : 0);
    }
    pace.period = avr_usec_to_cycles(avr, pace_us);
    avr_cycle_timer_register(avr, pace.period, pace_timer, NULL);

    emit("ready pty=%s board=%s f_cpu=%u speed=%g held=%d reset_on_open=%d bootloader=%s pty1=%s",
         bridge ? br.slavename : pty.pty.slavename, board->name, avr->frequency, pace.speed, hold,
         bridge, boot_desc, pty1.pty.slavename);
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
        if (boot_watch && in_app())
            app_entered();
        if (ext_reset_pending)
            external_reset();
        if (hang_pending)
            do_hang();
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
