"""Does the live view slow the daemon's control loop? Tick latency with and without clients.

Runs the same real-time bench scenario (the board emulations on ptys, the real daemon a
subprocess, as in production) three ways and reads the daemon's own per-tick measurement
(`latency_ms` in the run log: sonar frame decoded by the link's reader thread -> motor
command written):

  none      `eeec run` without --ui
  ui, 0     with --ui, no client connected
  ui, 5     with --ui and 5 WebSocket clients: 3 that read everything, 1 that reads once a
            second (a slow tablet) and 1 that never reads (a stalled one: its socket fills)

    .venv/bin/python perf/ui_latency.py [--scenario NAME] [--duration S] [--seed N] [--repeat N]

Prints p50/p99/max per variant and what the clients received. A figure, not a test: timings
depend on the machine (and on what else runs on it).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import socket
import sys
import tempfile
import threading
import time
import urllib.request

import numpy as np

from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Client(threading.Thread):
    """A WebSocket client of the live view; `pace_s` between reads (0: as fast as they come,
    None: never reads)."""

    def __init__(self, url: str, pace_s: float | None, stop: threading.Event) -> None:
        super().__init__(daemon=True)
        self.url, self.pace_s, self.stop = url, pace_s, stop
        self.received = 0
        self.connected_s = 0.0
        self.error = ""

    def run(self) -> None:
        from websockets.sync.client import connect

        while not self.stop.is_set():
            try:
                with connect(self.url, open_timeout=5, max_size=None) as ws:
                    t0 = time.monotonic()
                    try:
                        while not self.stop.is_set():
                            if self.pace_s is None:
                                time.sleep(0.1)
                                continue
                            json.loads(ws.recv(timeout=5))
                            self.received += 1
                            if self.pace_s:
                                time.sleep(self.pace_s)
                    finally:
                        self.connected_s += time.monotonic() - t0
                    return
            except Exception as exc:  # noqa: BLE001 - not up yet, or the daemon went away
                self.error = repr(exc)
                time.sleep(0.1)


def wait_up(url: str, stop: threading.Event) -> bool:
    while not stop.is_set():
        try:
            with urllib.request.urlopen(url, timeout=2):
                return True
        except OSError:
            time.sleep(0.05)
    return False


def one_run(args: argparse.Namespace, variant: str, out: pathlib.Path) -> tuple[np.ndarray, list[Client]]:
    daemon_args: list[str] = []
    clients: list[Client] = []
    stop = threading.Event()
    if variant != "none":
        port = free_port()
        daemon_args = ["--ui", f"127.0.0.1:{port}"]
        if variant == "ui, 5":
            url = f"ws://127.0.0.1:{port}/ws"
            clients = [Client(url, pace, stop) for pace in (0.0, 0.0, 0.0, 1.0, None)]

            def start_clients() -> None:
                if wait_up(f"http://127.0.0.1:{port}/api/info", stop):
                    for c in clients:
                        c.start()
            threading.Thread(target=start_clients, daemon=True).start()
    try:
        res = run_bench(BenchOptions(args.scenario, seed=args.seed, duration_s=args.duration, out_dir=out,
                                     plots=False, realtime=True, daemon_args=daemon_args))
    finally:
        stop.set()
        for c in clients:
            c.join(5)
    from eeec.runlog import read_log

    log = read_log(res.log_path)
    lat = log.column("latency_ms")
    running = log.column("daemon_state") == "running"
    return lat[running & np.isfinite(lat)], clients


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="leader_aggressive")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each variant (interleaved)")
    args = ap.parse_args(argv)
    variants = ["none", "ui, 0", "ui, 5"]
    lat: dict[str, list[np.ndarray]] = {v: [] for v in variants}
    client_notes: list[str] = []
    with tempfile.TemporaryDirectory(prefix="eeec-ui-latency-") as tmp:
        for r in range(args.repeat):
            for v in variants:
                arr, clients = one_run(args, v, pathlib.Path(tmp) / f"{r}-{v.replace(', ', '-')}")
                lat[v].append(arr)
                if clients:
                    kinds = ("fast", "fast", "fast", "1 Hz", "stalled")
                    client_notes.append(", ".join(
                        f"{k} {c.received / max(c.connected_s, 1e-9):.1f}/s" if c.connected_s else f"{k} -"
                        for k, c in zip(kinds, clients)))
    print(f"tick latency (sonar frame decoded -> motor command written), running ticks, "
          f"{args.scenario} seed {args.seed}, {args.duration:g} s x {args.repeat}")
    for v in variants:
        a = np.concatenate(lat[v]) if lat[v] else np.array([])
        if a.size == 0:
            print(f"  {v:<7} no ticks")
            continue
        p50, p90, p99 = np.percentile(a, [50, 90, 99])
        print(f"  {v:<7} n={a.size:<6} p50={p50:.3f} ms  p90={p90:.3f} ms  p99={p99:.3f} ms  max={a.max():.3f} ms")
    for note in client_notes:
        print(f"  clients (messages/s): {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
