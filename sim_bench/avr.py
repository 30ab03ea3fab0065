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
"""
from __future__ import annotations

import collections
import dataclasses
import math
import os
import pathlib
import signal
import subprocess
import threading
import time
from typing import Callable, Iterable, Sequence

HARNESS = pathlib.Path(__file__).resolve().parent / "harness" / "build" / "eeec-avr"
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


class AvrBoard:
    """A firmware ELF running in the harness as the thalamus or motor board."""

    def __init__(self, elf: str | os.PathLike, board: str,
                 harness: str | os.PathLike | None = None, *, speed: float = 1.0,
                 extra_args: Sequence[str] = (), ready_timeout: float = 10.0,
                 history: int = 200_000, hold: bool = False) -> None:
        if board not in BOARDS:
            raise ValueError(f"board must be one of {BOARDS}, got {board!r}")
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
        self._stderr: collections.deque[str] = collections.deque(maxlen=200)
        self._eof = False
        self._closed = False
        self._proc = subprocess.Popen(
            [str(exe), "--board", board, "--speed", repr(float(speed)), *(["--hold"] if hold else []),
             *extra_args, str(elf)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read_stdout, name="avr-stdout", daemon=True)
        self._err_reader = threading.Thread(target=self._read_stderr, name="avr-stderr", daemon=True)
        self._reader.start()
        self._err_reader.start()
        try:
            ready = self.wait_for(lambda e: e.kind == "ready", timeout=ready_timeout)
        except BaseException:
            self.close()
            raise
        self.pty_path: str = ready.fields["pty"]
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
                if len(self._events) >= self._history:
                    cut = self._history // 2
                    del self._events[:cut]
                    self._dropped += cut
                self._events.append(ev)
                self._track(ev)
                self._cond.notify_all()
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def _read_stderr(self) -> None:
        assert self._proc.stderr is not None
        for raw in self._proc.stderr:
            self._stderr.append(raw.rstrip("\n"))

    def _track(self, ev: Event) -> None:
        t = ev.t_us
        if ev.kind == "pin" and len(ev.words) >= 2 and t is not None:
            self._pins[ev.words[0]] = PinState(int(ev.words[1]), t)
        elif ev.kind == "pwm" and t is not None:
            self._pwm = PwmState(ev.int("duty"), ev.int("dir"), t,
                                 int(ev.fields.get("ocr", 0)), int(ev.fields.get("top", 0)))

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
        with self._cond:
            while True:
                evs = self._events
                for i in range(max(0, seen - self._dropped), len(evs)):
                    if predicate(evs[i]):
                        return evs[i]
                seen = self._dropped + len(evs)
                if self._eof:
                    raise HarnessError(f"harness exited before the event came\n{self._diag()}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no matching harness event within {timeout} s\n{self._diag()}")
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
        if self._closed or self._proc.stdin is None:
            raise HarnessError("board is closed")
        try:
            self._proc.stdin.write(line + "\n")
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError) as exc:
            raise HarnessError(f"harness is gone ({exc})\n{self._diag()}") from exc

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
                self._proc.stdin.close()
            except (BrokenPipeError, OSError):
                pass

    def send_signal(self, sig: int) -> None:
        self._proc.send_signal(sig)

    def close(self, timeout: float = 5.0) -> int:
        """Stops the harness (quit, then SIGTERM, then SIGKILL) and returns its exit code."""
        if not self._closed:
            self._closed = True
            try:
                if self._proc.stdin is not None and not self._proc.stdin.closed:
                    self._proc.stdin.write("quit\n")
                    self._proc.stdin.close()
            except (BrokenPipeError, OSError, ValueError):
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
        return f"AvrBoard({self.elf.name!r}, {self.board!r}, pty={getattr(self, 'pty_path', None)!r})"


def slopes_permille_per_s(history: Iterable[PwmState]) -> list[float]:
    """Signed duty slope between consecutive PWM changes (reverse counts negative)."""
    pts = [(h.t_us, -h.permille if h.direction else h.permille) for h in history]
    return [(b - a) * 1e6 / (tb - ta) for (ta, a), (tb, b) in zip(pts, pts[1:]) if tb > ta]
