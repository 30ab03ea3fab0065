"""The daemon's main loop: sonar frame -> percept -> controller -> motor command.

Drive states (the motor board is only ever driven in RUNNING):
  WAITING  no fresh sonar data, a link down, or just started: every command
           sent is a safety brake (which also builds the command stream the
           firmware wants to see before it accepts a re-arm)
  ARMING   enough consecutive valid frames and a live motor link: a rearm was
           sent; the state waits for a MotorStatus that postdates it and is armed
  RUNNING  every sonar frame produces a drive or brake command from the controller

Anything that makes the data stale (no fresh front measurement for sonar_loss_s,
a front measurement that failed: no_echo or timeout, at the first one; a disconnect,
motor status lost, a failsafe the host did not ask for, a dead wheel encoder, a front reading that contradicts odometry) sends a brake at once, logs why
and drops back to WAITING; the links reconnect with backoff on their own, and driving
resumes only after `front_pings_to_rearm` fresh front pings and a successful re-arm.
Freshness is judged per front measurement (daemon/front.py): side frames never
refresh the front.

While RUNNING the daemon's own guards clip the controller (unknown means unknown):
  creep       the speed is held to safety.creep_mps while the thalamus says its front has
              heard no echo since it powered on or for no_echo_creep_s (front_echo_age_ms),
              the range in force is short of the stopping distance, or the speed is unknown
              (daemon/encoder.py)
  permanence  an object that vanished from nearer than it could have left the beam is
              dead-reckoned with the odometer; at the stopping distance the daemon brakes

`DaemonCore` is the whole of that logic as a step function: `step(now, items)`
takes the frames that arrived (as `Inbound` items) and the time, sends the
commands through the ports and returns; it has no threads and never sleeps,
and every decision takes its time from `now` (or the clock it is given), so the
lockstep bench drives it in virtual time. `Daemon` is the real-time wrapper
`eeec run` uses: one reader thread per port feeding an inbox, the monotonic
clock, and a loop that calls `step` whenever frames arrive or 10 ms pass.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import queue
import sys
import threading
import time
from typing import Any, Callable, Iterable, Mapping, TextIO

from eeec.controller import Command, Controller, Decision, log_columns
from eeec.runlog import GENERIC_COLUMNS, RunLogWriter
from eeec.v2v.codec import FearMessage

from . import board_rules, wire
from .actuation import MODE_BRAKE, MODE_DRIVE, MODE_EMERGENCY, MODE_REARM, Actuation, SpeedController
from .config import DaemonConfig
from .encoder import EncoderWatch
from .front import ALIVE, FrontWatch
from .percept import EgoSpeed, PerceptBuilder, SonarFrame
from .ports import Inbound, PortFactory
from .status import StatusLine
from .supervisor import UP, IdentityMismatch, LinkSupervisor, Note

WAITING, ARMING, RUNNING = "waiting", "arming", "running"
# guards: what the daemon's own envelope did to this tick's command
GUARD_NONE, GUARD_CREEP, GUARD_PERMANENCE = "", "creep", "permanence"
LOCKED_RETRY_S = 0.25   # a setting the thalamus refused as locked is sent again this often


def _echo_m(distance_m: float, status: str) -> float | None:
    return distance_m if status == "ok" else 0.0 if status == "too_close" else None
REARM_RETRY_S = 0.3
_log = logging.getLogger("eeec.daemon")
# events an operator must see (the rest are INFO: connects, identify, config, arming)
# The motor board refuses a DRIVE within EEEC_MIN_COMMAND_INTERVAL_MS (2 ms) of the last command it
# obeyed (its command-rate bound; cross-checked in tests/bench_physics/test_safe_settings.py): a new
# decision that close after a resend waits, with a margin for the line's jitter.
MIN_DRIVE_GAP_S = 0.005

_WARN_EVENTS = frozenset({"disconnect", "open_failed", "failsafe", "stop", "encoder_fault", "board_reset",
                          "identity_mismatch", "front_fault", "permanence", "config_locked"})


class DaemonCore:
    """The daemon's state machine, driven by `step(now, items)`; see the module docstring."""

    def __init__(self, controller: Controller, cfg: DaemonConfig,
                 ports: Mapping[str, tuple[str, PortFactory]], log: RunLogWriter | None = None,
                 status: StatusLine | None = None, clock: Callable[[], float] = time.monotonic,
                 err: TextIO | None = None, started: float | None = None,
                 inbox: "queue.Queue[Inbound] | None" = None) -> None:
        self.controller, self.cfg, self.log, self.clock = controller, cfg, log, clock
        # the controller's own columns: the log's header when there is a log, else what it declares
        self._columns = tuple(c for c in log.columns) if log is not None else log_columns(controller)
        # what _log_tick takes from Decision.details, and the link counter columns (once, not per tick)
        generic = frozenset(GENERIC_COLUMNS)
        self._detail_columns = tuple(c for c in self._columns if c not in generic)
        self.status = status
        self.err = err or sys.stderr
        # with an inbox, reader threads fill it (Daemon); without one, step() polls the ports
        self.inbox = inbox
        self.sups = {role: LinkSupervisor(role, device, factory, inbox, cfg, clock)
                     for role, (device, factory) in ports.items()}
        self.thalamus, self.motor = self.sups["thalamus"], self.sups["motor"]
        self._counter_columns = tuple((sup, f"{role}_ok", f"{role}_crc_errors", f"{role}_seq_gaps")
                                      for role, sup in self.sups.items())
        # the closing-speed estimate the config names, else the one the controller asks for (eeec.tracking)
        estimator = cfg.percept.closing_estimator
        if estimator == "controller":
            estimator = getattr(controller, "closing_estimator", "regression")
        self.builder = PerceptBuilder.for_estimator(estimator, cfg.percept)
        self.speed = SpeedController(cfg.speed_loop)
        self.ego = EgoSpeed(cfg.percept.ego_window_s)
        self.ego_speed = 0.0
        self.sonar_clock = wire.Unwrapper(1 << 32, 1e-6)
        self.motor_clock = wire.Unwrapper(1 << 32, 1e-3)
        self.state = WAITING
        self.front = FrontWatch(cfg.safety)
        self.encoder = EncoderWatch(cfg)
        self.last_valid_sonar = -math.inf   # host time of the newest fresh front measurement
        self.creep = ""                  # why the speed is held to creep ("" = it is not)
        self.guard = GUARD_NONE          # what the daemon's guards did to the last command
        self.permanence_gap: float | None = None   # dead-reckoned gap to a vanished object
        self.front_fault = ""            # the front contradicts odometry (latched until it moves)
        self.locked_settings: dict[str, int] = {}  # thalamus settings refused as locked: resent
        self._locked_t = -math.inf
        self.motor_status: wire.MotorState | None = None
        self.motor_status_t = -math.inf
        self.command_seq = 0
        self.commands_since_trip = 0
        self.last_command_t = -math.inf
        self.deferred_act: Actuation | None = None   # a DRIVE held back by MIN_DRIVE_GAP_S
        self.last_act: Actuation | None = None
        self.rearm_seq: int | None = None
        self.rearm_t = -math.inf
        self.running_since_seq = 0
        self.emergency_latched = False   # we asked for emergency_stop: failsafe expected
        self.encoder_fault = False       # latched until the motor board reconnects or reboots
        self.fear_level = 0              # the level FearState carries (0 until a controller gives one)
        self.fear_intensity = 0.0
        self.fear_known = False          # the controller has a fear level (baselines have none: no FearState)
        self._fear_state_t = -math.inf
        # V2V fear expression: a callable taking an eeec.v2v.FearMessage (eeec run: a MulticastSender's
        # send when [v2v] enabled; the bench or a co-simulation may set its own); None: no broadcast
        self.v2v_sink: Callable[[FearMessage], Any] | None = None
        self.v2v_seq = 0
        self.v2v_sent = 0
        self.v2v_errors = 0
        self._v2v_next = -math.inf
        self.next_heartbeat = 0.0
        self.loop_max_us = 0
        self.tick = 0
        self.started = clock() if started is None else started   # host_time_s origin
        self.now = self.started
        self.exit_code = 0
        self.last_row: dict[str, Any] = {}
        # the live view's eeec.ui.hub.TelemetryHub (eeec run --ui); None: no UI, nothing published
        self.telemetry: Any = None

    # ------------------------------------------------------------------ the step
    def step(self, now: float, items: Iterable[Inbound] = ()) -> None:
        """Everything due at `now`: links kept up, the frames `items` (and, without reader
        threads, what the ports hold) handled in order, then the periodic work.
        Raises IdentityMismatch for a refused board (the caller shuts down)."""
        self.now = now
        for sup in self.sups.values():
            self._notes(sup.maintain(now))
        pending = list(items)
        if self.inbox is None:
            for sup in self.sups.values():
                pending += sup.poll(now)
        for item in pending:
            self._handle(item)
        self._periodic(now)
        self.loop_max_us = max(self.loop_max_us, int((self.clock() - now) * 1e6))

    def shutdown(self, now: float | None = None) -> None:
        """Brakes (the vehicle must not keep going once nobody drives it), logs, closes."""
        self.now = self.clock() if now is None else now
        if self.motor.writable:
            self._send_motor(self._safety_brake(), self.now)
        self._event("shutdown", f"state {self.state}, {self.tick} ticks")
        for sup in self.sups.values():
            sup.close()
        if self.status:
            self.status.close()
        if self.log:
            self.log.close()

    def refuse(self, exc: IdentityMismatch) -> None:
        self._event("identity_mismatch", str(exc))
        print(f"eeec run: refused: {exc}", file=self.err)
        self.exit_code = 2

    # ------------------------------------------------------------------ events
    def _event(self, name: str, detail: str = "") -> None:
        t = self.now - self.started
        if self.log:
            self.log.event(t, name, detail)
        level = logging.WARNING if name in _WARN_EVENTS else logging.INFO
        if _log.isEnabledFor(level):
            _log.log(level, detail, extra={"fields": {"event": name, "t_s": round(t, 3), "state": self.state}})
        if self.telemetry is not None:
            self.telemetry.event(t, name, detail)
        if self.status:
            self.status.message(f"[{name}] {detail}")

    def _notes(self, notes: list[Note]) -> None:
        for n in notes:
            self._event(n.name, n.detail)
            if n.name == "disconnect":
                self._link_lost(n.role)
        if notes:
            # the brake for a lost link is out (`_link_lost`): only now are dropped ports closed,
            # which can block on a pulled cable (the real-time daemon closes in a thread)
            for sup in self.sups.values():
                sup.reap()

    def _link_lost(self, role: str) -> None:
        if role == "motor":
            self.motor_status = None
            self.commands_since_trip = 0
        self._to_waiting(f"{role} link lost", sensors_stale=role == "thalamus")

    def _to_waiting(self, why: str, sensors_stale: bool = False, emergency: bool = False) -> None:
        if sensors_stale:
            self.front.alive_pings = 0   # driving resumes only after new consecutive front pings
        if self.state != WAITING:
            self._event("stop", why)
            self.state = WAITING
            self.rearm_seq = None
            brake = self._safety_brake()
            if emergency:
                brake = Actuation(MODE_EMERGENCY, 0, 1000, 0.0)
            self._send_motor(brake, self.now)

    # ------------------------------------------------------------------ inbound
    def _handle(self, item: Inbound) -> None:
        sup = self.sups.get(item.role)
        if sup is None or not sup.accept(item):
            return
        if item.msg is None:
            self._notes(sup.drop(self.now, item.error or "closed"))
            return
        sup.last_rx = item.t_rx
        msg = wire.decode(item.msg)
        if isinstance(msg, wire.Identity):
            was_up = sup.up
            self._notes(sup.on_identity(msg, item.t_rx))
            # behind the stock stk500v2 boot loader reset_cause reads unknown (it clears MCUSR):
            # an Identify nobody asked for is what says the board rebooted
            rebooted = was_up and sup.unsolicited(item.t_rx)
            if (sup.up and not was_up) or rebooted:
                # a new connection or a board that rebooted under us: what we knew of it is
                # stale, and it has forgotten its settings (no EEPROM): send them again
                self._board_fresh(item.role, rebooted)
                for key, value in board_rules.send_order(item.role, getattr(self.cfg.boards, item.role)):
                    self._notes(sup.send(wire.config_set(key, value), item.t_rx))
            return
        if sup.state != UP:
            return  # nothing counts before the board has identified itself
        if isinstance(msg, wire.Sonar) and item.role == "thalamus":
            self._on_sonar(msg, item.t_rx)
        elif isinstance(msg, wire.MotorState) and item.role == "motor":
            self._on_motor_status(msg, item.t_rx)
        elif isinstance(msg, wire.ConfigAck):
            self._event("config", f"{item.role}: {msg.key} = {msg.value} ({msg.status})")
            if item.role == "thalamus":
                self._on_thalamus_config(msg)
        elif isinstance(msg, wire.BoardEvent):
            self._event("board_event", f"{item.role}: {msg.code} detail={msg.detail}")

    def _on_thalamus_config(self, ack: "wire.ConfigAck") -> None:
        """A setting the thalamus refused as locked (the motor board still says armed) is sent
        again until it takes; the daemon does not arm on the board's defaults meanwhile."""
        wanted = dict(self.cfg.boards.thalamus)
        if ack.key not in wanted:
            return
        if ack.status == "locked":
            if ack.key not in self.locked_settings:
                self._event("config_locked", f"thalamus refused {ack.key} = {wanted[ack.key]} (locked while "
                                             f"armed): the motor board is put in failsafe and it is sent again")
            self.locked_settings[ack.key] = wanted[ack.key]
            if self.motor_status is not None and not self.motor_status.failsafe and self.motor.writable:
                # the lock follows the motor board's armed state: put it in failsafe (also from
                # WAITING, whose "brake" loss mode leaves it armed)
                self._to_waiting("thalamus settings locked")
                self._send_motor(Actuation(MODE_EMERGENCY, 0, 1000, 0.0), self.now)
        elif ack.status == "ok":
            self.locked_settings.pop(ack.key, None)

    def _board_fresh(self, role: str, rebooted: bool) -> None:
        """Forget the state built from a board's earlier life (its clock, its data)."""
        if role == "motor":
            self.commands_since_trip = 0
            self._fear_state_t = -math.inf   # a rebooted board has forgotten the level: at once
            self.ego.reset()
            self.motor_clock = wire.Unwrapper(1 << 32, 1e-3)
            self.motor_status = None
            self.encoder_fault = False
            self.encoder.reset()
            if rebooted:
                # the motor board rebooted under us: it is in failsafe again
                self._to_waiting("motor board reset")
        else:
            self.builder.reset()
            self.sonar_clock = wire.Unwrapper(1 << 32, 1e-6)
            self.controller.reset()
            self.front.reset()
            self.front_fault = ""
            self.locked_settings.clear()
            if rebooted:
                # its settings are lost and locked while the motor board says armed: emergency
                # stop (failsafe), then the settings again (on the Identify), then N fresh pings
                self._to_waiting("thalamus board reset", sensors_stale=True, emergency=True)
            self._event("state_reset", f"{role}: percept and controller state reset")

    def _on_motor_status(self, st: wire.MotorState, t_rx: float) -> None:
        self.motor_status, self.motor_status_t = st, t_rx
        estimate = self.ego.update(self.motor_clock.unwrap(st.board_time_raw), st.odometer_m, st.speed_mps)
        fault = self.encoder.update(st, t_rx, estimate)
        self.ego_speed = self.encoder.speed_mps   # unknown speed: the worst plausible one
        if fault and self.state == RUNNING and not self.encoder_fault:
            self.encoder_fault = True
            self._event("encoder_fault", f"{fault}: stopped until the motor board resets")
            self._to_waiting("wheel encoder silent")
        seq_after = (lambda s: s is not None and wire.seq_newer_or_equal(st.last_command_seq, s))
        if self.state == ARMING and seq_after(self.rearm_seq):
            if not st.failsafe:
                self.state = RUNNING
                self.running_since_seq = st.last_command_seq
                self.emergency_latched = False
                self.speed.reset(self.ego_speed)
                self._event("armed", f"motor armed (command {st.last_command_seq})")
            elif t_rx - self.rearm_t > REARM_RETRY_S:
                self._send_rearm(t_rx)
        elif self.state == RUNNING and st.failsafe and \
                wire.seq_newer_or_equal(st.last_command_seq, self.running_since_seq):
            if self.emergency_latched and st.failsafe_reason == "host_request":
                return  # the emergency stop we asked for; re-armed when the agent lets go
            self._event("failsafe", f"motor board in failsafe: {st.failsafe_reason}")
            if st.failsafe_reason == "encoder_stall" and not self.encoder_fault:
                # the board found its wheel encoder silent under drive: latched as our own check's
                self.encoder_fault = True
                self._event("encoder_fault", "the motor board's encoder_stall: stopped until the motor board resets")
            self.commands_since_trip = 0
            self.state = WAITING
            self.rearm_seq = None

    def _odometer_at(self, t: float) -> float | None:
        """The odometer now: the last MotorStatus's, carried on at the ego speed (a report is up to
        50 ms old, 0.15 m at 3 m/s: dead reckoning must not start that late)."""
        st = self.motor_status
        if st is None:
            return None
        return st.odometer_m + max(0.0, self.ego_speed) * min(max(0.0, t - self.motor_status_t), 0.1)

    def _on_sonar(self, s: wire.Sonar, t_rx: float) -> None:
        self.tick += 1
        board_t = self.sonar_clock.unwrap(s.timestamp_raw)
        ego = self.ego_speed if self.motor_status is not None else 0.0
        odometer = self._odometer_at(t_rx)
        fresh = self.front.frame(s, t_rx, odometer, board_t, ego)   # a new front measurement in this frame
        if self.front.failed and self.state in (RUNNING, ARMING):
            # no_echo / timeout: the sensor failed (a working one answers its no-target pulse)
            self._to_waiting(f"front sonar failed: {self.front.failed}", sensors_stale=True)
        valid = fresh and s.front_status in ALIVE
        if valid:
            self.last_valid_sonar = self.front.last_alive_t
        frame = SonarFrame(board_t, _echo_m(s.front_m, s.front_status), _echo_m(s.left_m, s.left_status),
                           _echo_m(s.right_m, s.right_status),
                           front_fresh=fresh, front_clear=s.front_status == "out_of_range",
                           left_fresh=s.left_fresh, right_fresh=s.right_fresh)
        percept = self.builder.update(frame, ego)
        self.permanence_gap = self.front.dead_reckoned_gap(odometer)
        if self.permanence_gap is not None and (percept.front_m is None or percept.front_m > self.permanence_gap):
            # a vanished object is where odometry puts it, closing at our speed: not a clear road
            percept = dataclasses.replace(percept, front_m=self.permanence_gap, closing_speed_mps=max(ego, 0.0),
                                          confidence=min(percept.confidence, 0.5))
        if self.front.fault != self.front_fault:
            self.front_fault = self.front.fault
            if self.front_fault:
                self._event("front_fault", f"the front sonar contradicts odometry: {self.front_fault}")
                self._to_waiting("front sonar fault", sensors_stale=True)
        decision = self.controller.step(percept, t_rx)
        fear_changed = self._take_fear(decision)
        act = self._actuation(decision, ego, t_rx)
        self._send_motor(act, self.now)
        if fear_changed:
            self._express_fear(self.now, True)   # after the command: it never waits behind a FearState
        t_sent = self.clock()   # for latency_ms only (the lockstep clock: = t_rx)
        self._maybe_arm(t_sent)
        self._log_tick(t_rx, t_sent, board_t, s, percept, decision, act, valid)

    # ------------------------------------------------------------------ decisions
    def _actuation(self, decision: Decision, ego: float, t: float) -> Actuation:
        self._update_creep(t)
        if self.state != RUNNING:
            self.guard = GUARD_NONE
            return self._safety_brake() if self.state == WAITING else self._hold_brake()
        cmd: Command = decision.command
        if self.emergency_latched and not cmd.emergency:
            # leaving an emergency stop: the board is in failsafe(host_request); hold the
            # brake until the firmware has seen its command stream, then rearm (_maybe_arm)
            self.state = WAITING
            self.emergency_latched = False
            return self._hold_brake()
        sf = self.cfg.safety
        if self._permanence_brakes(ego) and not (cmd.brake >= 1.0 or cmd.emergency):
            # a controller's soft brake is not enough once the vanished object is at the stopping
            # distance: full brake (its emergency stop or full brake already is one)
            return self.speed.brake(Command(0.0, brake=1.0), ego)
        cap = sf.creep_mps if self.creep else None
        act = self.speed.actuate(cmd, ego, t, cap)
        self.guard = GUARD_NONE
        if cap is not None and act.mode == MODE_DRIVE:
            self.guard = GUARD_CREEP
            if ego > cap + self.cfg.speed_loop.hold_tolerance_mps:
                act = self.speed.brake(Command(0.0, brake=1.0), ego)   # too fast for what is known
        if act.mode == MODE_EMERGENCY:
            self.emergency_latched = True
        return act

    def _permanence_brakes(self, ego: float) -> bool:
        """A vanished object dead-reckoned to the stopping distance: brake whatever the controller says."""
        gap = self.permanence_gap
        if gap is None or gap > self.cfg.safety.stopping_distance_m(ego):
            return False
        if self.guard != GUARD_PERMANENCE:
            self._event("permanence", f"a vanished object dead-reckoned {gap:.2f} m ahead at {ego:.2f} m/s: braking")
        self.guard = GUARD_PERMANENCE
        return True

    def _update_creep(self, now: float) -> None:
        why = self.front.creep_reason(now, self.cfg.speed_loop.max_speed_mps)
        if not why and self.encoder.unknown:
            why = "the speed is unknown (wheel encoder silent)"
        if bool(why) != bool(self.creep):
            self._event("creep", f"speed held to {self.cfg.safety.creep_mps:g} m/s: {why}" if why else
                        "creep limit lifted")
        self.creep = why

    def _safety_brake(self) -> Actuation:
        # always the full brake: a safety brake is never weaker than the emergency stop's
        return Actuation(self.cfg.timeouts.loss_brake_mode, 0, 1000, 0.0)

    def _hold_brake(self) -> Actuation:
        return Actuation(MODE_BRAKE, 0, self.cfg.speed_loop.brake_permille, 0.0)

    def _rearm_actuation(self) -> Actuation:
        return Actuation(MODE_REARM, 0, self.cfg.speed_loop.brake_permille, 0.0)

    def _maybe_arm(self, now: float) -> None:
        if self.state != WAITING or not self.motor.up or self.motor_status is None or self.encoder_fault:
            return
        if self.front.alive_pings < self.cfg.timeouts.front_pings_to_rearm or self.front_fault:
            return
        if self.locked_settings:
            return   # the thalamus still runs on settings other than ours
        if now - self.motor_status_t > self.cfg.timeouts.motor_status_loss_s:
            return
        if self.commands_since_trip < self.cfg.timeouts.rearm_min_commands:
            return  # the firmware wants a live command stream before a rearm
        self.state = ARMING
        self._send_rearm(now)

    def _send_rearm(self, now: float) -> None:
        self._send_motor(self._rearm_actuation(), now)
        self.rearm_seq = self.command_seq
        self.rearm_t = now
        self._event("rearm", f"command {self.command_seq}")

    # ------------------------------------------------------------------ outbound
    def _send_motor(self, act: Actuation, now: float) -> None:
        if not self.motor.writable:
            return      # no port, or the board may sit in its boot loader: not a byte to it
        if act.mode == MODE_DRIVE and now - self.last_command_t < MIN_DRIVE_GAP_S:
            self.deferred_act = act   # the board would refuse it (command rate): sent by _periodic
            return
        self.deferred_act = None
        self.command_seq = (self.command_seq + 1) & 0xFFFF
        msg = wire.motor_command(self.command_seq, act.mode, act.throttle_permille, act.brake_permille)
        notes = self.motor.send(msg, now)
        if act.mode == MODE_REARM:
            # after the rearm the board is stopped; hold the brake until armed is seen
            act = self._hold_brake()
        self.last_act = act
        self.last_command_t = now
        if not notes:
            if act.mode == MODE_EMERGENCY and (self.motor_status is None or not self.motor_status.failsafe):
                self.commands_since_trip = 0   # this one trips the failsafe: the stream starts after it
            else:
                self.commands_since_trip += 1
        self._notes(notes)

    def _periodic(self, now: float) -> None:
        to = self.cfg.timeouts
        if self.state in (RUNNING, ARMING) and now - self.front.last_alive_t > to.sonar_loss_s:
            age = now - self.front.last_alive_t
            self._to_waiting(f"no fresh front measurement for {age * 1000:.0f} ms", sensors_stale=True)
        if self.locked_settings and self.thalamus.up and now - self._locked_t >= LOCKED_RETRY_S:
            self._locked_t = now
            for key, value in board_rules.send_order("thalamus", tuple(self.locked_settings.items())):
                self._notes(self.thalamus.send(wire.config_set(key, value), now))
        if self.state == RUNNING and self.guard != GUARD_PERMANENCE and self.front.track is not None:
            # between sonar frames (33 ms, 0.1 m at 3 m/s) the dead-reckoned gap keeps shrinking
            self.permanence_gap = self.front.dead_reckoned_gap(self._odometer_at(now))
            if self._permanence_brakes(self.ego_speed):
                self._send_motor(self.speed.brake(Command(0.0, brake=1.0), self.ego_speed), now)
        if self.state == RUNNING and now - self.motor_status_t > to.motor_status_loss_s:
            self._to_waiting(f"no MotorStatus for {(now - self.motor_status_t) * 1000:.0f} ms")
        if self.deferred_act is not None and now - self.last_command_t >= MIN_DRIVE_GAP_S:
            self._send_motor(self.deferred_act, now)
        if self.motor.writable and now - self.last_command_t >= to.command_period_s:
            if self.state == RUNNING and self.last_act is not None:
                self._send_motor(self.last_act, now)
            elif self.state == ARMING:
                self._send_motor(self._hold_brake(), now)
            else:
                self._send_motor(self._safety_brake(), now)
        # the rearm goes out as soon as its conditions hold: the command stream the firmware wants
        # before it (rearm_min_commands) may complete here, between two sonar frames
        self._maybe_arm(now)
        self._express_fear(now, False)
        if now >= self.next_heartbeat:
            self.next_heartbeat = now + to.heartbeat_period_s
            self._heartbeat(now)
        if self.status:
            self.status.update(now, {**self.last_row, "state": self.state,
                                     "thalamus": self.thalamus.state, "motor": self.motor.state})
        if self.telemetry is not None:
            self.telemetry.periodic(now, self)

    # ------------------------------------------------------------------ fear expression
    def _take_fear(self, decision: Decision) -> bool:
        """The decision's fear level and intensity, if the controller has them; True when the level
        changed (or is the first one)."""
        level = decision.details.get("level")
        if not isinstance(level, (int, float)) or isinstance(level, bool) or level != level:
            return False
        new = max(0, min(4, int(level)))
        intensity = decision.details.get("fear_intensity")
        if isinstance(intensity, (int, float)) and not isinstance(intensity, bool) and math.isfinite(intensity):
            self.fear_intensity = min(1.0, max(0.0, float(intensity)))
        else:
            self.fear_intensity = new / 4.0
        changed = not self.fear_known or new != self.fear_level
        self.fear_level, self.fear_known = new, True
        return changed

    def _express_fear(self, now: float, changed: bool) -> None:
        """FearState to the motor board's indicator and the V2V broadcast: on a level change and
        periodically. A controller without a fear level expresses nothing (the indicator shows stale)."""
        if not self.fear_known:
            return
        if self.motor.writable and (changed or now - self._fear_state_t >= self.cfg.timeouts.fear_state_period_s):
            self._fear_state_t = now
            self._notes(self.motor.send(wire.fear_state(self.fear_level, self.fear_intensity), now))
        if self.v2v_sink is not None and (changed or now >= self._v2v_next):
            self._broadcast(now)

    def _broadcast(self, now: float) -> None:
        period = 1.0 / self.cfg.v2v.rate_hz
        if now >= self._v2v_next:   # a steady rate that keeps its phase; a level change does not move it
            self._v2v_next = self._v2v_next + period if now - self._v2v_next < period else now + period
        act = self.last_act
        braking = act is not None and (act.mode in (MODE_BRAKE, MODE_EMERGENCY) or act.brake_permille > 0)
        msg = FearMessage(self.cfg.v2v.vehicle_id, self.v2v_seq, now - self.started, self.fear_level,
                          self.fear_intensity, abs(self.ego_speed), braking)
        self.v2v_seq = (self.v2v_seq + 1) & 0xFFFF
        try:
            self.v2v_sink(msg)   # type: ignore[misc]
            self.v2v_sent += 1
        except Exception as exc:   # a sink must not stop the control loop
            self.v2v_errors += 1
            if self.v2v_errors == 1:
                self._event("v2v_error", f"broadcast sink failed: {exc!r} (counted from now on)")

    def _heartbeat(self, now: float) -> None:
        counts = [s.counters() for s in self.sups.values()]
        ok = sum(c.ok for c in counts)
        errors = sum(c.crc_errors + c.other_errors for c in counts)
        msg = wire.heartbeat(int((now - self.started) * 1000), ok, errors, self.loop_max_us)
        self.loop_max_us = 0
        for sup in self.sups.values():
            if sup.up:
                self._notes(sup.send(msg, now))

    # ------------------------------------------------------------------ log
    def _log_tick(self, t_rx: float, t_sent: float, board_t: float, s: "wire.Sonar", percept: Any,
                  decision: Decision, act: Actuation, valid: bool) -> None:
        cmd = decision.command
        row: dict[str, Any] = {
            "host_time_s": t_rx - self.started, "board_time_s": board_t, "tick": self.tick,
            "front_m": _echo_m(s.front_m, s.front_status), "front_status": s.front_status,
            "front_fresh": s.front_fresh,
            "left_m": _echo_m(s.left_m, s.left_status), "left_status": s.left_status,
            "right_m": _echo_m(s.right_m, s.right_status), "right_status": s.right_status,
            "ego_speed_mps": percept.ego_speed_mps, "closing_speed_mps": percept.closing_speed_mps,
            "confidence": percept.confidence,
            "controller": getattr(self.controller, "name", type(self.controller).__name__),
            "target_accel_mps2": cmd.accel_mps2, "brake_request": cmd.brake,
            "target_speed_mps": act.target_speed_mps, "throttle_permille": act.throttle_permille,
            "brake_permille": act.brake_permille,
            "mode": act.mode if self.motor.writable else "none",
            "fear_level_sent": self.fear_level, "daemon_state": self.state,
            "motor_failsafe": (None if self.motor_status is None else
                               (self.motor_status.failsafe_reason if self.motor_status.failsafe else "armed")),
            "latency_ms": (t_sent - t_rx) * 1000.0,
            "envelope_rule": None if self.motor_status is None else self.motor_status.envelope_rule,
            "envelope_gap_mm": (None if self.motor_status is None or self.motor_status.envelope_gap_m is None
                                else round(self.motor_status.envelope_gap_m * 1000)),
            "guard": self.guard, "creep": self.creep, "speed_unknown": int(self.encoder.unknown),
            "permanence_gap_m": self.permanence_gap,
        }
        details = decision.details
        for key in self._detail_columns:
            if key in details:
                value = details[key]
                if isinstance(value, (bool, int)):   # bools and IntEnums as plain numbers
                    value = int(value)
                row[key] = value
        for sup, ok_key, crc_key, gaps_key in self._counter_columns:
            c = sup.counters()
            row[ok_key], row[crc_key], row[gaps_key] = c.ok, c.crc_errors, c.seq_gaps
        self.last_row = row
        if self.telemetry is not None:
            self.telemetry.tick(row)
        if self.log:
            self.log.tick(row)


class Daemon(DaemonCore):
    """The real-time daemon: reader threads, the monotonic clock, `run()` until stopped."""

    def __init__(self, controller: Controller, cfg: DaemonConfig,
                 ports: Mapping[str, tuple[str, PortFactory]], log: RunLogWriter | None = None,
                 status: StatusLine | None = None, clock: Callable[[], float] = time.monotonic,
                 err: TextIO | None = None, started: float | None = None) -> None:
        super().__init__(controller, cfg, ports, log, status, clock, err, started, inbox=queue.Queue())
        self.stop_event = threading.Event()
        for sup in self.sups.values():
            sup.close_in_thread = True   # a close that hangs on a pulled cable must not stall the loop

    def request_stop(self) -> None:
        self.stop_event.set()

    def run(self) -> int:
        """Runs until request_stop(); returns the exit code (0, or 2 for a refused board)."""
        assert self.inbox is not None
        try:
            while not self.stop_event.is_set():
                items: list[Inbound] = []
                try:
                    items.append(self.inbox.get(timeout=0.01))
                    while True:   # a burst (e.g. after a reconnect) before the periodic work
                        items.append(self.inbox.get_nowait())
                except queue.Empty:
                    pass
                self.step(self.clock(), items)
        except IdentityMismatch as exc:
            self.refuse(exc)
        finally:
            self.shutdown()
        return self.exit_code
