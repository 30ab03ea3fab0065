"""The paper's Type 2 study (Table 7) in SUMO: a second, independent implementation.

`sim_bench.studies.netlogo` re-implements the NetLogo world in plain Python. Here the same
setups run in SUMO instead: the NetLogo torus is a 51-patch ring (1,554 m; a patch is
100 ft), the bullet and the target each drive a copy of it (NetLogo's turtles pass through
each other, SUMO's vehicles on one lane cannot), a tick is one SUMO step of 0.682 s
(1 patch at 100 mph), SUMO integrates the motion of the speeds we set (speedMode 0), and
distances come from SUMO's odometers. The tick logic (the target's fair coin, the bullet's
rule) is written again here from the paper, not imported, and the fear is the same
`EEECAgent` on the NetLogo appraisal (`netfear.NetLogoFear`). With the same seeds the two
implementations must give the same runs: `compare()` reports the largest differences.

Beyond the paper's open-loop bullet, `closed_loop()` lets the EEEC agent with the passenger
profile drive the bullet at Table 7's speeds (10-100 mph) behind the random target, on one
lane, and counts collisions.
"""
from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eeec.plant import closed_loop as plant_loop
from sim_bench.campaign import provenance
from sim_bench.studies import netlogo, paper
from sim_bench.studies.netfear import NetLogoFear
from sim_bench.studies.runner import derive_seed

from .cosim import lane_lengths
from .fleet import Fleet
from .networks import network_path
from .profiles import load_profile
from .sensing import SensorArray
from .sumo_backend import Sumo

__all__ = ["sumo_run", "compare", "closed_loop", "study", "study_kept", "RingPlant", "RingState"]

M_PER_PATCH = netlogo.PATCH_FT * 0.3048
MPS = netlogo.MPH_PER_SPEED * netlogo.MPH_TO_MPS      # m/s per patch/tick
TICK = netlogo.TICK_S


def _routes(path: Path, sep_patches: float, v0: float, same_ring: bool, length_m: float) -> None:
    x_b = 100.0
    x_t = x_b + sep_patches * M_PER_PATCH
    vt = ('<vType id="car" length="1" minGap="0" maxSpeed="80" accel="20" decel="20" emergencyDecel="20" '
          'sigma="0" speedFactor="1" speedDev="0"/>')
    r2 = "top bot" if same_ring else "top2 bot2"
    path.write_text(f'<routes>{vt}<route id="rb" edges="top bot" repeat="1000"/>'
                    f'<route id="rt" edges="{r2}" repeat="1000"/>'
                    f'<vehicle id="bullet" type="car" route="rb" depart="0" departPos="{x_b:.3f}" '
                    f'departSpeed="{v0 * MPS:.6f}"/>'
                    f'<vehicle id="target" type="car" route="rt" depart="0" departPos="{x_t:.3f}" '
                    f'departSpeed="{v0 * MPS:.6f}"/></routes>')


def _start(sumo: Sumo, tmp: str, sep: float, v0: float, same_ring: bool, seed: int) -> float:
    net = network_path("ring_netlogo")
    lanes = lane_lengths(net)
    ring = lanes["top_0"] + lanes["bot_0"] + lanes[":A_0_0"] + lanes[":B_0_0"]
    routes = Path(tmp, "t2.rou.xml")
    _routes(routes, sep, v0, same_ring, ring)
    sumo.start(["-r", str(routes), "--step-length", f"{TICK:.6f}", "--seed", str(seed % 2**31), "--no-step-log", "true",
                "--no-warnings", "true", "--collision.action", "warn", "--collision.mingap-factor", "0",
                "--time-to-teleport", "-1", "--duration-log.disable", "true"], net)
    T = sumo.mod
    T.simulationStep()     # both inserted; nothing has moved yet
    for v in ("bullet", "target"):
        T.vehicle.setSpeedMode(v, 0)
        T.vehicle.setLaneChangeMode(v, 0)
    return ring


def sumo_run(setup: netlogo.Setup, seed: int, fear: NetLogoFear, ticks: int = paper.TICKS, rule: str = "netlogo",
             backend: str = "auto") -> list[dict[str, Any]]:
    """One BehaviorSpace run in SUMO: a row per tick, the columns of `netlogo.simulate`."""
    if rule not in netlogo.RULES:
        raise ValueError(f"unknown bullet rule {rule!r} (choose from: {', '.join(netlogo.RULES)})")
    rng = np.random.default_rng(seed)
    lo, hi = setup.min_velocity, setup.max_velocity
    sumo = Sumo(backend)
    rows: list[dict[str, Any]] = []
    fear.reset()
    with tempfile.TemporaryDirectory(prefix="eeec-t2-") as tmp:
        ring = _start(sumo, tmp, setup.separation, lo, False, seed)
        T = sumo.mod
        try:
            v_b = v_t = lo
            x_b0, x_t0 = 0.0, setup.separation * M_PER_PATCH
            prev = float(setup.separation)
            collisions = 0
            # SUMO's clock counts milliseconds: its step is 0.682 s, not the tick's 0.681818 s. A tick moves
            # `fd speed` patches, so the speed set is that distance over SUMO's own step.
            per_tick = M_PER_PATCH / T.simulation.getDeltaT()
            for tick in range(1, ticks + 1):
                # 1. move, both at the speed chosen last tick (SUMO integrates x += v dt)
                vb_used, vt_used = v_b, v_t
                T.vehicle.setSpeed("bullet", v_b * per_tick)
                T.vehicle.setSpeed("target", v_t * per_tick)
                T.simulationStep()
                xb = x_b0 + T.vehicle.getDistance("bullet")
                xt = x_t0 + T.vehicle.getDistance("target")
                gap = (xt - xb) / M_PER_PATCH                 # unwrapped, patches
                collided = False
                if rule == "ssd":
                    if gap <= 0.0:
                        # the bullet reached the target: counted, and from here it follows it
                        collided = True
                        collisions += 1
                        x_b0 += (xt - xb)
                        gap = 0.0
                        v_b = min(v_b, v_t)
                    dist = gap
                else:
                    prev_gap = gap + (vb_used - vt_used)
                    if gap * prev_gap < 0.0:
                        collided = True
                        collisions += 1
                    d = abs(xt - xb) % ring
                    dist = min(d, ring - d) / M_PER_PATCH     # NetLogo's `distance` on the torus
                ssd = netlogo.ssd_feet(netlogo.MPH_PER_SPEED * vb_used) / netlogo.PATCH_FT
                closing = prev - dist
                prev = dist
                f, level = fear(dist, vb_used, closing, tick)
                row = dict(tick=tick, rule=rule, bullet_speed=vb_used, target_speed=vt_used, ssd=ssd, distance=dist,
                           gap=gap, fear=f, level=level, collision=collided, collisions=collisions)
                if rule == "ssd":
                    v_b = v_b + setup.accel_bullet if dist > ssd else v_b - setup.decel_bullet
                else:
                    v_b = v_b + setup.accel_bullet - setup.decel_bullet
                v_b = min(hi, max(lo, v_b))
                v_t = v_t + setup.accel_target if rng.random() < 0.5 else v_t - setup.decel_target
                v_t = min(hi, max(lo, v_t))
                rows.append(row)
        except sumo.fatal_errors() as exc:
            raise sumo.failure(exc, tick * TICK) from None
        finally:
            sumo.close()
    return rows


def compare(reps: int = 10, setups: tuple[int, ...] = (1, 2, 3, 4, 5), backend: str = "auto", base_seed: int = 1) -> list[dict[str, Any]]:
    """NetLogo re-implementation vs SUMO, both rules, `reps` seeds per setup: one row per (rule, setup)."""
    fear = NetLogoFear()
    out = []
    for rule in netlogo.RULES:
        for row in paper.TABLE7:
            if row["setup"] not in setups:
                continue
            setup = netlogo.Setup.from_table7(row)
            d_dist = d_fear = 0.0
            agg = {"netlogo": [], "sumo": []}
            for rep in range(reps):
                seed = derive_seed(base_seed, f"type2/setup{setup.setup}", rep)   # the experiment's own seeds
                fear.reset()
                a = netlogo.simulate(setup, seed, fear, ticks=paper.TICKS, rule=rule)
                b = sumo_run(setup, seed, fear, ticks=paper.TICKS, rule=rule, backend=backend)
                for x, y in zip(a, b):
                    d_dist = max(d_dist, abs(x["distance"] - y["distance"]))
                    d_fear = max(d_fear, abs(x["fear"] - y["fear"]))
                for name, rows in (("netlogo", a), ("sumo", b)):
                    agg[name].append((np.mean([r["fear"] for r in rows]), min(r["distance"] for r in rows),
                                      rows[-1]["distance"], rows[-1]["collisions"]))
            rec: dict[str, Any] = {"rule": rule, "setup": setup.setup, "reps": reps,
                                   "max_abs_distance_patches": d_dist, "max_abs_fear": d_fear}
            for name, vals in agg.items():
                arr = np.array(vals)
                rec[f"{name}_fear_mean"] = float(arr[:, 0].mean())
                rec[f"{name}_distance_min"] = float(arr[:, 1].min())
                rec[f"{name}_distance_final"] = float(arr[:, 2].mean())
                rec[f"{name}_collisions"] = int(arr[:, 3].sum())
            out.append(rec)
    return out


@dataclass(frozen=True)
class RingState:
    """What the bullet's sensing reads on the ring, at SUMO's time `t`."""

    t: float
    stepped_from: float        # the time the last step began (0 before the first)
    bullet_mps: float
    target_mps: float
    gap_m: float               # bullet front to target rear; NaN when the target is not its leader


class RingPlant:
    """The closed Type 2 on SUMO's ring (eeec.plant.Plant): `step(dt, accel)` drives the bullet at
    `accel` (m/s^2, from its speed now, within 0..v_max), flips the target's fair coin once per
    NetLogo tick (Table 7's rates, between its speed limits) and steps SUMO; it counts the bullet's
    collisions (each new contact once)."""

    def __init__(self, sumo: Sumo, setup: netlogo.Setup, rng: np.random.Generator, v_max_mps: float,
                 lo: float, hi: float) -> None:
        self._T, self._setup, self._rng = sumo.mod, setup, rng
        self._v_max, self._lo, self._hi = v_max_mps, lo, hi
        self._v_target = lo
        self._next_flip = TICK
        self._in_contact = False
        self.collisions = 0
        self._state = self._read(0.0)

    @property
    def t(self) -> float:
        return self._state.t

    @property
    def state(self) -> RingState:
        return self._state

    def _read(self, stepped_from: float) -> RingState:
        T = self._T
        lead = T.vehicle.getLeader("bullet", 500.0)
        return RingState(T.simulation.getTime(), stepped_from, T.vehicle.getSpeed("bullet"),
                         T.vehicle.getSpeed("target"), lead[1] if lead and lead[0] == "target" else math.nan)

    def step(self, dt: float, accel: float) -> RingState:
        T, now = self._T, self._state
        T.vehicle.setSpeed("bullet", max(0.0, min(self._v_max, now.bullet_mps + accel * dt)))
        if now.t + 1e-9 >= self._next_flip:
            self._next_flip += TICK
            setup = self._setup
            step_v = (setup.accel_target if self._rng.random() < 0.5 else -setup.decel_target) * MPS
            self._v_target = min(self._hi, max(self._lo, self._v_target + step_v))
        # the target changes speed at its NetLogo rate over one tick
        T.vehicle.setSpeed("target", self._v_target)
        T.simulationStep()
        hit = any(c.collider == "bullet" for c in T.simulation.getCollisions())
        if hit and not self._in_contact:
            self.collisions += 1
        self._in_contact = hit
        self._state = self._read(now.t)
        return self._state


def closed_loop(setup: netlogo.Setup, seed: int, ticks_s: float = paper.TICKS * TICK, step_s: float = 0.1,
                backend: str = "auto") -> dict[str, Any]:
    """The EEEC agent (passenger profile, radar) drives the bullet behind Table 7's random target
    on one lane, at 10 Hz, as a traffic Fleet of one (its braking, limits and actuation delay); the
    target flips its fair coin once per NetLogo tick (RingPlant)."""
    prof = load_profile("passenger")
    rng = np.random.default_rng(seed)
    fleet = Fleet("eeec", prof, 1, setup.max_velocity * MPS, step_s)
    fleet.add("bullet")
    sensor = SensorArray(prof.sensor, 1, np.random.default_rng([seed, 1]))
    veh = prof.vehicle
    sumo = Sumo(backend)
    lo, hi = setup.min_velocity * MPS, min(setup.max_velocity * MPS, veh.v_max_mps)
    min_gap, min_ttc, levels = math.inf, math.inf, set()

    def drive(s: RingState) -> float:
        pc = sensor.update(s.t, np.array([s.gap_m]), np.array([s.bullet_mps - s.target_mps]),
                           np.array([s.bullet_mps]))
        out = fleet.step(s.t, pc.front_m, pc.closing_mps, pc.confidence, np.array([s.bullet_mps]), None)
        levels.add(int(out.level[0]))
        return float(out.accel[0])

    t = 0.0
    with tempfile.TemporaryDirectory(prefix="eeec-t2c-") as tmp:
        net = network_path("ring_netlogo")
        routes = Path(tmp, "c.rou.xml")
        vt = (f'<vType id="car" length="{veh.length_m}" minGap="0" maxSpeed="80" accel="20" decel="20" '
              'emergencyDecel="20" sigma="0" speedFactor="1" speedDev="0"/>')
        x_b = 100.0
        x_t = x_b + setup.separation * M_PER_PATCH + veh.length_m
        routes.write_text(f'<routes>{vt}<route id="r" edges="top bot" repeat="1000"/>'
                          f'<vehicle id="bullet" type="car" route="r" depart="0" departPos="{x_b:.3f}" '
                          f'departSpeed="{lo:.4f}"/><vehicle id="target" type="car" route="r" depart="0" '
                          f'departPos="{x_t:.3f}" departSpeed="{lo:.4f}"/></routes>')
        sumo.start(["-r", str(routes), "--step-length", f"{step_s:g}", "--seed", str(seed % 2**31), "--no-step-log", "true",
                    "--no-warnings", "true", "--collision.action", "warn", "--collision.mingap-factor", "0",
                    "--time-to-teleport", "-1", "--duration-log.disable", "true"], net)
        T = sumo.mod
        try:
            T.simulationStep()
            for v in ("bullet", "target"):
                T.vehicle.setSpeedMode(v, 0)
            plant = RingPlant(sumo, setup, rng, veh.v_max_mps, lo, hi)
            # a step that began before the end is the last one (the loop ends after it)
            for s, _ in plant_loop(plant, drive, step_s, running=lambda s: s.stepped_from < ticks_s):
                t = s.t
                if s.gap_m == s.gap_m:
                    min_gap = min(min_gap, s.gap_m)
                    if s.bullet_mps - s.target_mps > 1e-6:
                        min_ttc = min(min_ttc, max(s.gap_m, 0.0) / (s.bullet_mps - s.target_mps))
            collisions = plant.collisions
        except sumo.fatal_errors() as exc:
            raise sumo.failure(exc, t) from None
        finally:
            sumo.close()
    return {"setup": setup.setup, "seed": seed, "collisions": collisions,
            "min_gap_m": min_gap if math.isfinite(min_gap) else None,
            "min_ttc_s": min_ttc if math.isfinite(min_ttc) else None, "max_level": max(levels) if levels else 0}


def study_kept(path: Path, reps: int, seeds: int, setups: tuple[int, ...] = (1, 2, 3, 4, 5),
               backend: str = "auto") -> dict[str, Any]:
    """`study`, kept in the JSON file `path` with the commit and code fingerprint that made it: read
    from it when this code made it, else run and written there (the traffic page's campaign resumes
    without running Type 2 again, and never shows Type 2 rows of other code)."""
    here = provenance.current()
    if path.exists():
        kept = json.loads(path.read_text())
        if kept.get("fingerprint") == here.fingerprint:
            return kept
    t2 = {**study(reps, seeds, setups, backend=backend), **provenance.meta(here)}
    path.write_text(json.dumps(t2, default=float))
    return t2


def study(reps: int, seeds: int, setups: tuple[int, ...] = (1, 2, 3, 4, 5), backend: str = "auto") -> dict[str, Any]:
    """The Type 2 part of the traffic page: `compare` with `reps` seeds per setup and rule, and
    `closed_loop` for seeds 1..`seeds` of each setup."""
    closed = [closed_loop(netlogo.Setup.from_table7(r), seed, backend=backend)
              for r in paper.TABLE7 if r["setup"] in setups for seed in range(1, seeds + 1)]
    return {"compare": compare(reps=reps, setups=setups, backend=backend), "closed_loop": closed}
