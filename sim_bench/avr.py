"""Python side of the simavr harness: boot a firmware ELF as an emulated board.

    with AvrBoard(elf, "motor", hold=True) as board:
        link = serial.Serial(board.pty_path, 115200)      # the board's UART0
        board.start()                                     # out of reset now
        board.wait_for(lambda e: e.is_pin("brake", 1), timeout=2)
        board.set_encoder_rate(800)

`AvrBoard` spawns ``sim_bench/harness/build/eeec-avr`` (build it with
``make -C sim_bench/harness``), reads its line protocol on a background thread
(see sim_bench/harness/README.md) and keeps every event with its board-time
stamp (``t_us``: emulated CPU time in µs, not host time). Waiting is done on a
condition variable: nothing here polls.

Lockstep (virtual time): the caller owns the clock and the board runs only
when told to, deterministically; its UART travels through this object instead
of a pty.

    with AvrBoard(elf, "motor", lockstep=True) as board:
        board.write_uart(encode(MotorCommand(...), seq=0))   # queued, no wait
        events = board.run_until(1000)                       # board time 1 ms
        data = board.read_uart()                             # what the board sent

There the harness's stdout is read synchronously in the caller's thread (no
reader thread, no hand-off per call). To step two boards on two cores:
``a.run_start(t); b.run_start(t); ea = a.run_wait(); eb = b.run_wait()``
(or ``run_all([a, b], t)``).

An Arduino Mega as it comes: the stock stk500v2 boot loader in the boot
section (every reset starts there; ~0.83 s later it jumps to the sketch unless
bytes arrive) and the USB-serial chip's DTR auto-reset (opening the port
resets the board):

    with AvrBoard(elf, "motor", bootloader=STOCK_BOOTLOADER, reset_on_open=True) as board:
        link = Link.open(board.pty_path, flush_on_open=False)   # resets the board
        board.wait_app(since=mark)                               # the boot loader handed over
        avrdude_upload(board.pty_path, other_elf)                # or flash it through the boot loader
"""
from __future__ import annotations

import binascii
import collections
import dataclasses
import math
import os
import pathlib
import select
import signal
import subprocess
import threading
import time
from typing import Callable, Iterable, NamedTuple, Sequence

from eeec import paths
from eeec.flash import upload

HARNESS = paths.harness_exe()     # built by make -C sim_bench/harness (eeec.paths.make)
# the Mega 2560's stock boot loader as Debian's arduino-core-avr ships it (source next to it)
STOCK_BOOTLOADER = pathlib.Path("/usr/share/arduino/hardware/arduino/avr/bootloaders/stk500v2/"
                                "stk500boot_v2_mega2560.hex")
SENSORS = ("front", "left", "right")
BOARDS = ("thalamus", "motor")


class HarnessError(RuntimeError):
    """The harness refused a command, died, or never became ready."""


@dataclasses.dataclass(frozen=True)
class Event:
    """One line from the harness, e.g. ``pin brake 1 t_us=250512``."""

    kind: str                     # first word: pwm, pin, trig, echo, ok, err, ...
    words: tuple[str, ...]        # the other words without '='
    fields: dict[str, str]        # the key=value words
    line: str
    wall: float                   # time.monotonic() when it was read (diagnostics only)

    @property
    def t_us(self) -> int | None:
        """Board time of the event in µs, if the line carries one."""
        v = self.fields.get("t_us")
        return int(v) if v is not None else None

    def int(self, key: str) -> int:
        return int(self.fields[key])

    def is_pin(self, name: str, value: int | None = None) -> bool:
        """True for ``pin <name> <value>`` (any value if None)."""
        return (self.kind == "pin" and len(self.words) >= 2 and self.words[0] == name
                and (value is None or int(self.words[1]) == value))

    @staticmethod
    def parse(line: str, wall: float | None = None) -> "Event":
        parts = line.split()
        kind = parts[0] if parts else ""
        words, fields = [], {}
        for p in parts[1:]:
            key, eq, value = p.partition("=")
            if eq:
                fields[key] = value
            else:
                words.append(p)
        return Event(kind, tuple(words), fields, line,
                     time.monotonic() if wall is None else wall)


class UartBurst(NamedTuple):
    """Bytes the board's UART0 sent (lockstep): one ``tx`` line of the harness.
    t_us / end_us: board time the firmware wrote the first / last byte to the
    UART (each byte then takes one byte time on the wire)."""

    t_us: int
    end_us: int
    data: bytes


@dataclasses.dataclass(frozen=True)
class PinState:
    value: int
    t_us: int


@dataclasses.dataclass(frozen=True)
class PwmState:
    permille: int
    direction: int
    t_us: int
    ocr: int
    top: int


@dataclasses.dataclass(frozen=True)
class LedState:
    """A PWM output without a direction (the motor board's fear indicator, ``fear`` lines)."""

    permille: int
    t_us: int
    ocr: int
    top: int


class AvrBoard:
    """A firmware ELF running in the harness as the thalamus or motor board."""

    def __init__(self, elf: str | os.PathLike, board: str,
                 harness: str | os.PathLike | None = None, *, speed: float | None = None,
                 extra_args: Sequence[str] = (), ready_timeout: float = 10.0,
                 history: int = 200_000, hold: bool = False, lockstep: bool = False,
                 cpus: Iterable[int] | None = None, bootloader: str | os.PathLike | None = None,
                 reset_on_open: bool = False) -> None:
        """speed: board seconds per wall second (default 1; paced mode only).
        lockstep=True: virtual time; the board runs only in run_until() /
        run_start(), its UART is write_uart() / read_uart(), pty_path is None.
        bootloader: an Intel HEX boot loader (STOCK_BOOTLOADER: the Mega's
        stk500v2) loaded into the boot section next to the ELF; every reset
        starts there, and an ``app`` event says when it handed over.
        reset_on_open=True (paced mode, not with hold): opening the pty resets
        the board, as the DTR line of a Mega's USB-serial chip does (``port``
        and ``reset cause=external`` events).
        cpus: run the harness process on these CPUs only (Linux affinity).
        Lockstep is a ping-pong of short runs: waking a process on another
        core costs more than a context switch on the same one, so one board
        steps fastest on the caller's CPU, two boards with one of them there
        and the other on a second CPU (perf/lockstep.py measures it)."""
        if board not in BOARDS:
            raise ValueError(f"board must be one of {BOARDS}, got {board!r}")
        if lockstep and (hold or speed is not None):
            raise ValueError("lockstep=True takes neither hold nor speed: the caller's run_until() "
                             "sets the pace")
        if reset_on_open and (lockstep or hold):
            raise ValueError("reset_on_open=True needs a pty and a running board: not with lockstep or hold "
                             "(reset() resets a lockstep board)")
        boot_args: list[str] = []
        if bootloader is not None:
            if not pathlib.Path(bootloader).exists():
                raise FileNotFoundError(f"boot loader {bootloader} does not exist")
            boot_args = ["--bootloader", str(bootloader)]
        if reset_on_open:
            boot_args.append("--reset-on-open")
        exe = pathlib.Path(harness) if harness is not None else HARNESS
        if not exe.exists():
            raise FileNotFoundError(f"harness {exe} not built: run make -C sim_bench/harness")
        elf = pathlib.Path(elf)
        if not elf.exists():
            raise FileNotFoundError(f"firmware ELF {elf} does not exist")
        self.board = board
        self.elf = elf
        self._cond = threading.Condition()
        self._history = max(1000, history)
        self._events: list[Event] = []   # a list (O(1) indexing), trimmed in halves
        self._dropped = 0                # events trimmed off the front so far
        self._pins: dict[str, PinState] = {}
        self._pwm: PwmState | None = None
        self._fear: LedState | None = None
        self._stderr: collections.deque[str] = collections.deque(maxlen=200)
        self._eof = False
        self._closed = False
        self.lockstep = lockstep
        # lockstep state: stdout bytes not yet split into lines, the events of
        # the run in progress (None: no run), UART output not yet read
        self._rbuf = b""
        self._run_events: list[Event] | None = None
        self._run_done: list[Event] | None = None
        self._uart_out: list[UartBurst] = []
        self._uart1_out: list[UartBurst] = []  # UART1, the link between the boards
        self.now_us = 0                  # lockstep: board time at the end of the last run
        # lockstep: command lines not yet written. The harness reads stdin only between runs, so
        # they go out with the next `run` line (or before anything waits for an answer) in one
        # write: one wake-up of the harness per run instead of one per line, the same lines in
        # the same order
        self._outbox = bytearray()
        self.writes = 0                  # lockstep: writes to the harness's stdin so far
        if lockstep:
            args = [str(exe), "--board", board, "--lockstep", *boot_args, *extra_args, str(elf)]
            self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, bufsize=0)
            assert self._proc.stdout is not None and self._proc.stdin is not None
            self._out_fd = self._proc.stdout.fileno()
            self._in_fd = self._proc.stdin.fileno()
            self._reader = None
        else:
            args = [str(exe), "--board", board, "--speed", repr(float(1.0 if speed is None else speed)),
                    *(["--hold"] if hold else []), *boot_args, *extra_args, str(elf)]
            self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, text=True, bufsize=1)
            self._reader = threading.Thread(target=self._read_stdout, name="avr-stdout", daemon=True)
            self._reader.start()
        self._err_reader = threading.Thread(target=self._read_stderr, name="avr-stderr", daemon=True)
        self._err_reader.start()
        try:
            if cpus is not None:
                os.sched_setaffinity(self._proc.pid, set(cpus))
            ready = self.wait_for(lambda e: e.kind == "ready", timeout=ready_timeout)
        except BaseException:
            self.close()
            raise
        pty = ready.fields["pty"]
        self.pty_path: str | None = None if pty == "none" else pty
        # paced: UART1 (the link to the other board) on a pty of its own; lockstep: write_uart(uart=1)
        self.pty1_path: str | None = ready.fields.get("pty1")
        self.ready = ready

    # ---- reader threads -------------------------------------------------

    def _read_stdout(self) -> None:
        assert self._proc.stdout is not None
        for raw in self._proc.stdout:
            line = raw.strip()
            if not line:
                continue
            ev = Event.parse(line)
            with self._cond:
                self._record(ev)
                self._cond.notify_all()
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def _read_stderr(self) -> None:
        assert self._proc.stderr is not None
        for raw in self._proc.stderr:
            if isinstance(raw, bytes):
                raw = raw.decode(errors="replace")
            self._stderr.append(raw.rstrip("\n"))

    # ---- lockstep: stdout read synchronously, in the caller's thread -------

    def _pump(self, timeout: float | None = None) -> bool:
        """Reads what the harness wrote (waiting up to `timeout` s for it; None:
        as long as it takes) and handles every complete line. False on timeout."""
        self._flush_out()                 # whatever it is waited for may answer a queued line
        if timeout is not None:
            ready, _, _ = select.select([self._out_fd], [], [], max(0.0, timeout))
            if not ready:
                return False
        data = os.read(self._out_fd, 1 << 16)
        if not data:
            with self._cond:
                self._eof = True
                if self._rbuf:
                    self._line(self._rbuf)
                    self._rbuf = b""
            return True
        if self._rbuf:
            data = self._rbuf + data
        lines = data.split(b"\n")
        self._rbuf = lines.pop()
        with self._cond:
            for raw in lines:
                self._line(raw)
        return True

    def _line(self, raw: bytes) -> None:
        # the frequent lines first, parsed by hand: tx / tx1 (UART0 / UART1 output) and at
        if raw.startswith(b"tx "):
            end = raw.index(b" ", 3)
            f = dict(w.split(b"=", 1) for w in raw[end + 1:].split())
            self._uart_out.append(UartBurst(int(f[b"t_us"]), int(f.get(b"end_us", f[b"t_us"])),
                                            binascii.unhexlify(raw[3:end])))
            return
        if raw.startswith(b"tx1 "):
            end = raw.index(b" ", 4)
            f = dict(w.split(b"=", 1) for w in raw[end + 1:].split())
            self._uart1_out.append(UartBurst(int(f[b"t_us"]), int(f.get(b"end_us", f[b"t_us"])),
                                             binascii.unhexlify(raw[4:end])))
            return
        if raw.startswith(b"at t_us="):
            self.now_us = int(raw[8:].split(None, 1)[0])
            if self._run_events is not None:
                self._run_done, self._run_events = self._run_events, None
            return
        line = raw.decode(errors="replace").strip()
        if not line:
            return
        ev = Event.parse(line)
        self._record(ev)
        if self._run_events is not None:
            self._run_events.append(ev)

    def _record(self, ev: Event) -> None:
        """Into the history (trimmed in halves past `history`) and the pin/PWM state."""
        if len(self._events) >= self._history:
            cut = self._history // 2
            del self._events[:cut]
            self._dropped += cut
        self._events.append(ev)
        self._track(ev)

    def _track(self, ev: Event) -> None:
        t = ev.t_us
        if ev.kind == "pin" and len(ev.words) >= 2 and t is not None:
            self._pins[ev.words[0]] = PinState(int(ev.words[1]), t)
        elif ev.kind == "pwm" and t is not None:
            self._pwm = PwmState(ev.int("duty"), ev.int("dir"), t,
                                 int(ev.fields.get("ocr", 0)), int(ev.fields.get("top", 0)))
        elif ev.kind == "fear" and t is not None:
            self._fear = LedState(ev.int("duty"), t, int(ev.fields.get("ocr", 0)), int(ev.fields.get("top", 0)))

    # ---- state --------------------------------------------------------------

    def pin(self, name: str) -> PinState | None:
        """Latest level of a named output pin (brake, dir) and when it changed."""
        with self._cond:
            return self._pins.get(name)

    @property
    def brake(self) -> int | None:
        p = self.pin("brake")
        return p.value if p else None

    @property
    def direction(self) -> int | None:
        p = self.pin("dir")
        return p.value if p else None

    @property
    def pwm(self) -> PwmState | None:
        with self._cond:
            return self._pwm

    @property
    def pwm_permille(self) -> int | None:
        p = self.pwm
        return p.permille if p else None

    @property
    def fear(self) -> LedState | None:
        """The motor board's fear indicator (FEAR_LED_PIN): duty, OCR and TOP, when it last changed."""
        with self._cond:
            return self._fear

    def fear_history(self, since: int = 0) -> list[LedState]:
        return [LedState(e.int("duty"), e.t_us or 0, int(e.fields.get("ocr", 0)), int(e.fields.get("top", 0)))
                for e in self.events("fear", since)]

    def events(self, kind: str | None = None, since: int = 0) -> list[Event]:
        """Copy of the event history (optionally one kind, from index `since`)."""
        with self._cond:
            evs = self._events[max(0, since - self._dropped):]
        return [e for e in evs if kind is None or e.kind == kind]

    def mark(self) -> int:
        """Index of the next event, for wait_for(..., since=mark)."""
        with self._cond:
            return self._dropped + len(self._events)

    def pwm_history(self, since: int = 0) -> list[PwmState]:
        return [PwmState(e.int("duty"), e.int("dir"), e.t_us or 0, int(e.fields.get("ocr", 0)),
                         int(e.fields.get("top", 0))) for e in self.events("pwm", since)]

    @property
    def stderr_tail(self) -> str:
        return "\n".join(self._stderr)

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None and not self._eof

    # ---- waiting ------------------------------------------------------------

    def wait_for(self, predicate: Callable[[Event], bool], timeout: float = 5.0,
                 since: int = 0) -> Event:
        """First event from index `since` on for which predicate holds.

        Raises TimeoutError after `timeout` s of wall time, HarnessError if the
        harness exits first."""
        deadline = time.monotonic() + timeout
        seen = since
        with self._cond:     # lockstep: no reader thread contends for it; _pump reads in this thread
            while True:
                evs = self._events
                for i in range(max(0, seen - self._dropped), len(evs)):
                    if predicate(evs[i]):
                        return evs[i]
                seen = self._dropped + len(evs)
                if self._eof:
                    raise HarnessError(f"harness exited before the event came\n{self._diag()}")
                left = deadline - time.monotonic()
                if left <= 0 or (self.lockstep and not self._pump(left)):
                    raise TimeoutError(f"no matching harness event within {timeout} s\n{self._diag()}")
                if not self.lockstep:
                    self._cond.wait(left)

    def _diag(self) -> str:
        last = [e.line for e in self._events[-8:]]
        return ("last events:\n  " + "\n  ".join(last) + "\nstderr:\n  "
                + "\n  ".join(list(self._stderr)[-10:]))

    # ---- commands -----------------------------------------------------------

    def command(self, line: str, ack: str | None = None, timeout: float = 5.0,
                wait: bool = True) -> Event | None:
        """Sends one command line; waits for the answer whose kind is `ack`
        (``ok``/``err`` by default) and raises HarnessError on ``err``.
        wait=False returns None at once (a refusal then only shows up as an
        ``err`` event in the history)."""
        mark = self.mark()
        word = line.split()[0]
        self._send(line)
        if not wait:
            return None
        if ack is None:
            ev = self.wait_for(lambda e: e.kind == "err" or (e.kind == "ok" and e.words[:1] == (word,)),
                               timeout, since=mark)
        else:
            ev = self.wait_for(lambda e: e.kind in (ack, "err"), timeout, since=mark)
        if ev.kind == "err":
            raise HarnessError(f"harness refused {line!r}: {ev.line}")
        return ev

    def _send(self, line: str) -> None:
        if self.lockstep:
            self._send_raw((line + "\n").encode())
            return
        if self._closed or self._proc.stdin is None:
            raise HarnessError("board is closed")
        try:
            self._proc.stdin.write(line + "\n")
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError) as exc:
            raise HarnessError(f"harness is gone ({exc})\n{self._diag()}") from exc

    def _send_raw(self, data: bytes) -> None:
        """Lockstep: queues the lines for the harness (written by _flush_out)."""
        if self._closed:
            raise HarnessError("board is closed")
        self._outbox += data

    def _flush_out(self) -> None:
        """Writes the queued lines in one go (before every wait for the harness's output)."""
        if not self._outbox:
            return
        data, self._outbox = bytes(self._outbox), bytearray()
        try:
            while data:
                data = data[os.write(self._in_fd, data):]
        except (BrokenPipeError, OSError) as exc:
            raise HarnessError(f"harness is gone ({exc})\n{self._diag()}") from exc
        self.writes += 1

    # ---- lockstep: running and the UART -------------------------------------

    def _need_lockstep(self, what: str) -> None:
        if not self.lockstep:
            raise HarnessError(f"{what} needs AvrBoard(..., lockstep=True)")

    def write_uart(self, data: bytes, uart: int = 0) -> None:
        """Queues bytes for the board's UART0 (lockstep; uart=1: UART1, the
        link between the boards). They enter the UART during the next run, at
        the baud rate the firmware set, with simavr's flow control (nothing is
        lost however many are queued). No wait."""
        self._need_lockstep("write_uart")
        if uart not in (0, 1):
            raise ValueError(f"uart must be 0 (host link) or 1 (inter-board link), got {uart!r}")
        if not data:
            return
        data = bytes(data)
        word = b"rx " if uart == 0 else b"rx1 "
        step = 1000                       # 2000 hex digits: well within the harness's 4 KiB lines
        self._send_raw(b"".join(word + binascii.hexlify(data[i:i + step]) + b"\n"
                                for i in range(0, len(data), step)))

    def run_start(self, t_us: int) -> None:
        """Lets the board run until board time t_us (µs since reset) without
        waiting: collect the run with run_wait(). Only one run at a time."""
        self._need_lockstep("run_start")
        if self._run_events is not None:
            raise HarnessError("a run is already in progress: run_wait() first")
        t = int(t_us)
        if t < 0:
            raise ValueError(f"t_us must be >= 0, got {t_us!r}")
        self._run_events = []
        self._run_done = None
        self._send_raw(b"run %d\n" % t)
        self._flush_out()

    def run_wait(self, timeout: float | None = None) -> list[Event]:
        """Waits for the run started by run_start() to end; returns its events
        in order (the ``tx`` lines excepted: their bytes are in read_uart()).
        Answers to commands sent with wait=False since the previous wait are
        among them. Raises HarnessError if the harness refused something."""
        if self._run_events is None and self._run_done is None:
            raise HarnessError("no run in progress: run_start() first")
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._run_done is None:
            if self._eof:
                raise HarnessError(f"harness exited during the run\n{self._diag()}")
            left = None if deadline is None else deadline - time.monotonic()
            if (left is not None and left <= 0) or not self._pump(left):
                raise TimeoutError(f"the run did not end within {timeout} s\n{self._diag()}")
        events, self._run_done = self._run_done, None
        for e in events:
            if e.kind == "err":
                raise HarnessError(f"harness refused a command: {e.line}")
        return events

    def run_until(self, t_us: int) -> list[Event]:
        """Runs the board until board time t_us and returns the events of that
        run (run_start + run_wait). A time already passed runs nothing."""
        self.run_start(t_us)
        return self.run_wait()

    def read_uart(self) -> bytes:
        """The bytes the board's UART0 sent so far (lockstep), then forgotten."""
        out, self._uart_out = self._uart_out, []
        return b"".join(b.data for b in out)

    def read_uart1(self) -> bytes:
        """The bytes the board's UART1 (the link to the other board) sent so far (lockstep), then forgotten."""
        out, self._uart1_out = self._uart1_out, []
        return b"".join(b.data for b in out)

    def read_uart_bursts(self) -> list[UartBurst]:
        """Like read_uart(), with the board time of each burst."""
        out, self._uart_out = self._uart_out, []
        return out

    def set_distance(self, sensor: str, metres: float | None, wait: bool = True) -> Event | None:
        """Distance the sensor's next pings see (None: no echo at all).
        Returns the harness's ``ok`` event, whose t_us is when it took effect
        (None with wait=False)."""
        if sensor not in SENSORS:
            raise ValueError(f"sensor must be one of {SENSORS}, got {sensor!r}")
        if metres is None:
            return self.command(f"dist {sensor} none", wait=wait)
        if not 0 <= metres <= 100:
            raise ValueError(f"distance must be within 0..100 m, got {metres!r}")
        return self.command(f"dist {sensor} {round(metres * 1000)}", wait=wait)

    def set_encoder_rate(self, ticks_per_s: float, wait: bool = True) -> Event | None:
        """Encoder rate in pulses (slots, rising edges of channel A) per second;
        negative turns backwards on a quadrature encoder, 0 stops the wheel."""
        if not math.isfinite(ticks_per_s) or abs(ticks_per_s) > 100_000:
            raise ValueError(f"encoder rate must be finite and within +-100000/s, got {ticks_per_s!r}")
        return self.command(f"enc {float(ticks_per_s):.6g}", wait=wait)

    def start(self) -> Event:
        """Releases a board made with hold=True from reset (open its pty first:
        then not one byte of its boot output is missed)."""
        ev = self.command("start")
        assert ev is not None
        return ev

    def reset(self) -> Event:
        """An external reset (the RESET pin: MCUSR EXTRF), answered when done.
        With a boot loader the board starts in it again."""
        ev = self.command("reset")
        assert ev is not None
        return ev

    def hang(self) -> Event:
        """The main loop hangs (the harness's `hang`: the CPU stuck in a one-instruction loop,
        timers, PWM and ISRs running on): only the watchdog gets the board out. Answered when done."""
        ev = self.command("hang")
        assert ev is not None
        return ev

    def wait_app(self, since: int = 0, timeout: float = 5.0) -> Event:
        """The boot loader's next hand-over to the application from event index
        `since` (``app t_us=.. boot_us=..``: boot_us is the board time it spent
        in the boot loader since the last reset)."""
        return self.wait_for(lambda e: e.kind == "app", timeout=timeout, since=since)

    def upload(self, image: str | os.PathLike, timeout: float = 120.0,
               avrdude: str = "avrdude") -> subprocess.CompletedProcess:
        """Flashes `image` through the emulated boot loader with avrdude, as the
        Arduino IDE does a Mega (see avrdude_upload). Needs bootloader= and
        reset_on_open=True: opening the port is what resets the board."""
        if self.pty_path is None:
            raise HarnessError("upload needs a pty (not lockstep)")
        return avrdude_upload(self.pty_path, image, timeout=timeout, avrdude=avrdude)

    def board_time_us(self) -> int:
        ev = self.command("time", ack="time")
        assert ev is not None
        return ev.t_us or 0

    def stats(self) -> dict[str, float]:
        """The harness's counters (board vs wall time, sleeps, CPU time...)."""
        ev = self.command("stats", ack="stats")
        assert ev is not None
        return {k: float(v) for k, v in ev.fields.items()}

    # ---- lifetime -----------------------------------------------------------

    def end_input(self) -> None:
        """Closes the harness's stdin: it exits at once (reason=eof)."""
        if self._proc.stdin is not None and not self._proc.stdin.closed:
            try:
                if self.lockstep:
                    self._flush_out()
                self._proc.stdin.close()
            except (BrokenPipeError, OSError, HarnessError):
                pass

    def send_signal(self, sig: int) -> None:
        self._proc.send_signal(sig)

    def close(self, timeout: float = 5.0) -> int:
        """Stops the harness (quit, then SIGTERM, then SIGKILL) and returns its exit code."""
        if not self._closed:
            self._closed = True
            try:
                if self._proc.stdin is not None and not self._proc.stdin.closed:
                    if self.lockstep and self._outbox:
                        self._proc.stdin.write(bytes(self._outbox))    # queued lines before the quit
                        self._outbox.clear()
                    self._proc.stdin.write(b"quit\n" if self.lockstep else "quit\n")
                    self._proc.stdin.close()
            except (BrokenPipeError, OSError, ValueError):
                pass
        if self.lockstep:   # read the rest (the bye line) ourselves
            deadline = time.monotonic() + timeout
            try:
                while not self._eof and self._pump(deadline - time.monotonic()):
                    pass
            except (OSError, ValueError):
                pass
        try:
            rc = self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self._proc.send_signal(signal.SIGTERM)
            try:
                rc = self._proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                rc = self._proc.wait()
        if self._reader is not None:
            self._reader.join(timeout)
        self._err_reader.join(timeout)
        for f in (self._proc.stdout, self._proc.stderr):
            if f is not None:
                f.close()
        return rc

    def __enter__(self) -> "AvrBoard":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        mode = ", lockstep" if self.lockstep else f", pty={getattr(self, 'pty_path', None)!r}"
        return f"AvrBoard({self.elf.name!r}, {self.board!r}{mode})"


def avrdude_upload(port: str, image: str | os.PathLike, *, timeout: float = 120.0, avrdude: str = "avrdude",
                   verify: bool = True) -> subprocess.CompletedProcess:
    """The upload `eeec flash` makes (eeec.flash.upload_command: stk500v2 to the boot loader, no
    chip erase, read-back verify). On a pty avrdude cannot toggle DTR/RTS (it says
    ``ioctl("TIOCMGET")`` and goes on): with the harness's reset_on_open the open itself resets
    the board. Returns the finished process (returncode 0: written and verified)."""
    return upload(port, image, timeout=timeout, avrdude=avrdude, verify=verify)


def run_all(boards: Sequence[AvrBoard], t_us: int) -> list[list[Event]]:
    """Runs lockstep boards to the same board time in parallel (each harness
    is its own process): starts every run, then collects them in order."""
    for b in boards:
        b.run_start(t_us)
    return [b.run_wait() for b in boards]


def slopes_permille_per_s(history: Iterable[PwmState]) -> list[float]:
    """Signed duty slope between consecutive PWM changes (reverse counts negative)."""
    pts = [(h.t_us, -h.permille if h.direction else h.permille) for h in history]
    return [(b - a) * 1e6 / (tb - ta) for (ta, a), (tb, b) in zip(pts, pts[1:]) if tb > ta]
