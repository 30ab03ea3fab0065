"""One SUMO co-simulation run: our controllers drive their vehicles inside SUMO's traffic.

SUMO's traffic is the plant (`sumo_plant.SumoPlant`), driven by eeec.plant's closed loop. Each
step (the profile's `step_s`, 0.1 s): the plant's state gives every vehicle's speed and leader
(SUMO's subscriptions); the controlled vehicles' true gaps become percepts through the profile's
sensor (`sensing.py`), the fleet steps (`fleet.py`: all EEEC vehicles in one batch call), V2V
fear is delivered and sent (`expression.py`), and the command, each controlled vehicle's speed
for the next step, goes to the plant, which advances SUMO.

Speed mode: controlled vehicles run with speedMode 0, so SUMO applies the speed we set as
it is: no safe-speed clamp, no acceleration or deceleration limits of its own (the profile's
limits are applied by the fleet), no right-of-way braking. SUMO therefore cannot rescue our
controller, and a controller error ends in a collision. Collisions are detected by SUMO
(`--collision.action warn`, `--collision.mingap-factor 0`: physical contact, not minGap) and
each new colliding pair is counted once. Teleporting is off (`--time-to-teleport -1`): a jam
stays a jam. Human drivers are SUMO's Krauss (profile and scenario vType attributes).
"""
from __future__ import annotations

import math
import random
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from eeec.plant import closed_loop as plant_loop

from .expression import ChannelParams, V2VMedium
from .fleet import Fleet
from .profiles import Profile, load_profile
from .scenarios import Scenario
from .sensing import SensorArray
from .sumo_backend import Sumo, SumoFailed, check_network
from .sumo_plant import SpeedCommand, SumoPlant, Traffic, TrafficState

__all__ = ["RunOptions", "RunResult", "run", "lane_lengths"]


@dataclass
class RunOptions:
    controller: str = "eeec"
    penetration: float = 1.0
    seed: int = 1
    v2v: ChannelParams | None = None      # None: the scenario's [v2v] table (off unless it says enabled)
    backend: str = "auto"
    gui: bool = False
    duration_s: float | None = None
    record: bool = True                   # keep the per-step trajectories (time-space plots, the CSV)
    record_every: int = 1                 # ... every this many steps
    progress: Callable[[float, float], None] | None = None


@dataclass
class RunResult:
    summary: dict[str, Any]
    traj: dict[str, np.ndarray] = field(default_factory=dict)   # t, vid (index), pos_m, speed, kind, fear, level
    names: list[str] = field(default_factory=list)              # vid index -> SUMO id


def lane_lengths(net: Path) -> dict[str, float]:
    """Lane id -> length, read from the network file."""
    out: dict[str, float] = {}
    for lane in ET.parse(net).getroot().iter("lane"):
        out[lane.get("id")] = float(lane.get("length"))
    return out


def _vtype(vid: str, attrs: dict[str, Any]) -> str:
    return f'<vType id="{vid}" ' + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + "/>"


class _Setup:
    """The route file of a scenario: vehicle types and vehicles, and which are controlled."""

    def __init__(self, sc: Scenario, prof: Profile, opts: RunOptions, net: Path) -> None:
        self.sc, self.prof, self.opts = sc, prof, opts
        self.rng = random.Random(opts.seed)
        self.controlled: set[str] = set()
        self.aggressive: set[str] = set()
        self.kind_of: dict[str, str] = {}
        self.x0: dict[str, float] = {}          # ring: start position along the ring
        self.ring_length = 0.0
        lanes = lane_lengths(net)
        self.lanes = lanes
        veh = prof.vehicle
        human = {"carFollowModel": "Krauss", **prof.human, "maxSpeed": f"{sc.desired_speed_mps:g}",
                 "speedFactor": "1", "speedDev": "0"}
        human.update({k: v for k, v in sc.human.items()})
        aggressive = dict(human)
        aggressive.update({k: v for k, v in sc.aggressive.items()
                           if k not in ("share", "brakes_per_min", "brake_decel_mps2", "brake_drop")})
        ctl = {"length": veh.length_m, "width": veh.width_m, "minGap": veh.min_gap_m, "maxSpeed": veh.v_max_mps,
               "accel": veh.accel_max_mps2, "decel": veh.brake_max_mps2, "emergencyDecel": veh.brake_max_mps2,
               "speedFactor": 1, "speedDev": 0, "sigma": 0}
        if opts.controller.startswith("sumo:"):
            model = opts.controller.split(":", 1)[1]
            # time gaps: 1.0 s as our ACC's headway (acc.toml); CACC 0.6 s as in Milanes et al. (2014)
            ctl.update({"carFollowModel": model, "maxSpeed": sc.desired_speed_mps, "tau": 0.6 if model == "CACC" else 1.0,
                        "decel": min(4.5, veh.brake_max_mps2)})
        self.vtypes = _vtype("human", human) + _vtype("aggressive", aggressive) + _vtype("ctl", ctl)
        self.ctl_min_gap = veh.min_gap_m
        self.vehicles: list[str] = []
        getattr(self, f"_{sc.kind}")()

    def _pick_kind(self, controlled: bool) -> str:
        if controlled:
            return "ctl"
        share = float(self.sc.aggressive.get("share", 0.0))
        return "aggressive" if share > 0.0 and self.rng.random() < share else "human"

    def _add(self, vid: str, kind: str, xml: str) -> None:
        self.kind_of[vid] = kind
        if kind == "ctl":
            self.controlled.add(vid)
        elif kind == "aggressive":
            self.aggressive.add(vid)
        self.vehicles.append(xml)

    def _ring(self) -> None:
        sc = self.sc
        top, bot = self.lanes.get("top_0"), self.lanes.get("bot_0")
        if top is None or bot is None:
            raise SumoFailed(f"network {sc.network}: a ring needs edges 'top' and 'bot' (lanes top_0, bot_0)")
        internal = sum(v for k, v in self.lanes.items() if k.startswith(":"))
        self.ring_length = top + bot + internal
        n = sc.vehicles
        m = int(round(self.opts.penetration * n))
        # ours at random places (seeded): at any share some of them follow one another, which is
        # where fear expression can act
        ctl_idx = set(self.rng.sample(range(n), m))
        spacing = self.ring_length / n
        # enough laps for the run at the fastest any vehicle can go (a longer route costs SUMO time)
        laps = int(math.ceil(self.duration * max(self.prof.vehicle.v_max_mps, sc.desired_speed_mps)
                             / self.ring_length)) + 2
        self.routes = (f'<route id="rt" edges="top bot" repeat="{laps}"/>'
                       f'<route id="rb" edges="bot top" repeat="{laps}"/>')
        length_guard = max(float(self.prof.human.get("length", 5.0)), self.prof.vehicle.length_m)
        for i in range(n):
            x = i * spacing + length_guard     # the front bumper; clear of the lane start
            kind = self._pick_kind(i in ctl_idx)
            vid = f"{'e' if kind == 'ctl' else 'h'}{i:04d}"
            edge, pos = ("top", x) if x < top else ("bot", min(x - top, bot))
            self.x0[vid] = x
            self._add(vid, kind, f'<vehicle id="{vid}" type="{kind}" route="{"rt" if edge == "top" else "rb"}" '
                                 f'depart="0" departPos="{pos:.3f}" departSpeed="{sc.start_speed_mps:g}" '
                                 'insertionChecks="none"/>')   # placed evenly by us; all depart at t = 0

    def _highway(self) -> None:
        sc = self.sc
        if "road_0" not in self.lanes:
            raise SumoFailed(f"network {sc.network}: a highway needs one edge 'road'")
        self.routes = '<route id="r" edges="road"/>'
        t, k = 0.0, 0
        mean_h = 3600.0 / sc.flow_veh_h
        while t < self.duration:
            kind = self._pick_kind(self.rng.random() < self.opts.penetration)
            vid = f"{'e' if kind == 'ctl' else 'h'}{k:05d}"
            self._add(vid, kind, f'<vehicle id="{vid}" type="{kind}" route="r" depart="{t:.1f}" departPos="base" '
                                 f'departSpeed="desired" departLane="first"/>')
            k += 1
            t += max(1.0, self.rng.expovariate(1.0 / mean_h))

    def _platoon(self) -> None:
        sc = self.sc
        if "road_0" not in self.lanes:
            raise SumoFailed(f"network {sc.network}: a platoon needs one edge 'road'")
        self.routes = '<route id="r" edges="road"/>'
        length = max(self.prof.vehicle.length_m, float(self.prof.human.get("length", 4.5)))
        x = 200.0 + (sc.followers + 1) * (sc.start_gap_m + length)
        self._add("lead", "lead", f'<vehicle id="lead" type="human" route="r" depart="0" departPos="{x:.2f}" '
                                  f'departSpeed="{sc.desired_speed_mps:g}"/>')
        for i in range(1, sc.followers + 1):
            x -= sc.start_gap_m + length
            kind = "ctl" if self.opts.penetration >= 1.0 or self.rng.random() < self.opts.penetration else "human"
            vid = f"f{i:02d}"
            self._add(vid, kind, f'<vehicle id="{vid}" type="{kind}" route="r" depart="0" departPos="{x:.2f}" '
                                 f'departSpeed="{sc.desired_speed_mps:g}"/>')

    @property
    def duration(self) -> float:
        return self.opts.duration_s or self.sc.duration_s

    def write(self, path: Path) -> None:
        path.write_text("<routes>" + self.vtypes + self.routes + "".join(self.vehicles) + "</routes>")


def run(sc: Scenario, opts: RunOptions) -> RunResult:
    if sc.kind == "type2":
        raise ValueError("type2 scenarios run through sim_bench.traffic.type2")
    prof = load_profile(sc.profile)
    step = prof.step_s
    duration = opts.duration_s or sc.duration_s
    if opts.v2v is None:
        opts.v2v = ChannelParams.from_dict(sc.v2v)
    if opts.v2v.enabled and opts.controller != "eeec":
        raise ValueError(f"--v2v: only EEEC vehicles express fear (controller {opts.controller!r})")
    net = sc.network_file()
    sumo = Sumo(opts.backend, opts.gui)
    with tempfile.TemporaryDirectory(prefix="eeec-sumo-") as tmp:
        check_network(net)            # SUMO's own verdict on the file first (libsumo would crash on it)
        setup = _Setup(sc, prof, opts, net)
        routes = Path(tmp, "routes.rou.xml")
        setup.write(routes)
        args = ["-r", str(routes), "--step-length", f"{step:g}", "--seed", str(opts.seed % 2**31), "--no-step-log", "true",
                "--no-warnings", "true", "--collision.action", "warn", "--collision.mingap-factor", "0",
                "--collision.check-junctions", "true", "--time-to-teleport", "-1", "--duration-log.disable", "true",
                "--end", f"{duration + 10 * step:g}"]
        if opts.gui:
            args += ["--start", "true", "--quit-on-end", "true"]
        sumo.start(args, net, checked=True)
        try:
            return _loop(sumo, sc, prof, opts, setup, step, duration)
        finally:
            sumo.close()


def _loop(sumo: Sumo, sc: Scenario, prof: Profile, opts: RunOptions, setup: _Setup, step: float,
          duration: float) -> RunResult:
    """The fleet drives its vehicles in SUMO's traffic (a SumoPlant) through eeec.plant's closed
    loop; the figures of the summary are read off each step's traffic."""
    n_ctl = max(1, len(setup.controlled))
    fleet = Fleet(opts.controller, prof, n_ctl, sc.desired_speed_mps, step)
    drive = not fleet.sumo_model
    sensors = SensorArray(prof.sensor, n_ctl, np.random.default_rng([opts.seed, 1]))
    medium = V2VMedium(opts.v2v, step, np.random.default_rng([opts.seed, 2])) if opts.v2v.enabled else None
    human_gap = float(sc.human.get("minGap", prof.human.get("minGap", 2.5)))
    traffic = Traffic(scenario=sc, kind_of=setup.kind_of,
                      min_gap_of={"ctl": setup.ctl_min_gap, "human": human_gap, "lead": human_gap,
                                  "aggressive": float(sc.aggressive.get("minGap", human_gap))},
                      driven=frozenset(setup.controlled if drive else ()), aggressive=frozenset(setup.aggressive),
                      lookahead_m=max(prof.sensor.max_range_m * 1.5, 50.0))
    v_max = prof.vehicle.v_max_mps
    no_speeds = SpeedCommand(())

    def decide(s: TrafficState) -> SpeedCommand:
        """Ours that entered join the fleet (and the V2V channel), those that left leave it; each
        senses its leader, the fleet steps, and the speeds for the next step come out."""
        for vid in s.departed:
            if vid in setup.controlled:
                fleet.add(vid)
                if medium is not None:
                    medium.join(vid)
        for vid in s.arrived:
            fleet.remove(vid)
        if not (drive and fleet.slot):
            return no_speeds
        t, vehicles, leader_of = s.t, s.vehicles, s.leader_of
        n = fleet.capacity
        gap_true = np.full(n, np.nan)
        closing_true = np.zeros(n)
        ego = np.zeros(n)
        ahead = np.full(n, np.nan) if medium is not None else None
        for vid, k in fleet.slot.items():
            veh = vehicles.get(vid)
            if veh is None:
                continue
            ego[k] = veh.speed_mps
            lo = leader_of.get(vid)
            if lo is not None:
                gap_true[k] = lo[1]
                lv = vehicles.get(lo[0])
                closing_true[k] = ego[k] - (lv.speed_mps if lv else ego[k])
            if ahead is not None:
                ahead[k] = medium.ahead_fear(t, vid, lo[0] if lo else None)
        pc = sensors.update(t, gap_true, closing_true, ego)
        out = fleet.step(t, pc.front_m, pc.closing_mps, pc.confidence, ego, ahead)
        v_next = np.clip(ego + out.accel * step, 0.0, v_max)
        speeds = [(vid, float(v_next[k])) for vid, k in fleet.slot.items() if vid in s.present]
        if medium is not None:
            follower_of = {lo[0]: vid for vid, lo in leader_of.items() if vid in fleet.slot}
            for vid, k in fleet.slot.items():
                medium.send(t, vid, int(out.level[k]), float(out.fear[k]), float(ego[k]), bool(out.braking[k]))
            medium.deliver(t + step, follower_of)
        return SpeedCommand(speeds, out)

    steps = int(round(duration / step))

    def more(s: TrafficState) -> bool:
        """Whether to take another step; the progress every 100 steps."""
        if opts.progress is not None and s.steps and s.steps % 100 == 0:
            opts.progress(s.stepped_from, duration)
        return s.steps < steps

    ring = sc.kind == "ring"
    L = setup.ring_length
    # stop-and-go: below 2.5 % of the platform's top speed (1 m/s for a car), then above 7.5 % again
    v_jam, v_free = 0.025 * prof.vehicle.v_max_mps, 0.075 * prof.vehicle.v_max_mps
    index: dict[str, int] = {}
    names: list[str] = []
    laps: dict[str, int] = {}
    below: dict[str, bool] = {}
    min_ttc: dict[str, float] = {}
    min_gap: dict[str, float] = {}
    stops = 0
    veh_time = 0.0
    passages = 0
    speeds_sum = speeds_sq = 0.0
    speed_n = 0
    traj: dict[str, list] = {k: [] for k in ("t", "vid", "pos_m", "speed", "fear", "level")}
    pl_min: dict[str, float] = {}
    max_decel: dict[str, float] = {}
    prev_speed: dict[str, float] = {}
    fatal = sumo.fatal_errors()
    t = 0.0
    try:
        plant = SumoPlant(sumo, traffic, opts.seed)
        for s, command in plant_loop(plant, decide, step, running=more):
            t = s.t
            for vid in s.departed:
                if vid not in index:
                    index[vid] = len(names)
                    names.append(vid)
            measuring = t >= sc.warmup_s
            recording = opts.record and s.steps % opts.record_every == 0
            out = command.decision          # ours: this step's fear and level
            vehicles, leader_of = s.vehicles, s.leader_of
            for vid in s.present:
                veh = vehicles.get(vid)
                if veh is None:
                    continue
                v = veh.speed_mps
                lo = leader_of.get(vid)
                if lo is not None:
                    gap = lo[1]
                    lv = vehicles.get(lo[0])
                    if measuring and lv:
                        dv = v - lv.speed_mps
                        if dv > 1e-6:
                            min_ttc[vid] = min(min_ttc.get(vid, math.inf), max(gap, 0.0) / dv)
                        min_gap[vid] = min(min_gap.get(vid, math.inf), gap)
                if measuring:
                    speeds_sum += v
                    speeds_sq += v * v
                    speed_n += 1
                    veh_time += step
                    was = below.get(vid)
                    if was is None:
                        below[vid] = v < v_jam        # the state at the start of measuring is no event
                    elif was:
                        if v > v_free:
                            below[vid] = False
                    elif v < v_jam:
                        below[vid] = True
                        stops += 1
                    pv = prev_speed.get(vid)
                    if pv is not None:
                        max_decel[vid] = max(max_decel.get(vid, 0.0), (pv - v) / step)
                    if sc.kind == "platoon":
                        pl_min[vid] = min(pl_min.get(vid, math.inf), v)
                prev_speed[vid] = v
                if ring:
                    x = setup.x0.get(vid, 0.0) + veh.odometer_m
                    lap = int(x // L)
                    if measuring and lap > laps.get(vid, lap):
                        passages += 1
                    laps[vid] = lap
                    pos = x - lap * L
                else:
                    pos = veh.lane_pos_m
                    if sc.kind == "highway" and measuring:
                        was = laps.get(vid, 0)
                        now = int(pos >= sc.detector_m)
                        if now and not was:
                            passages += 1
                        laps[vid] = now
                if recording:
                    k = fleet.slot.get(vid) if out is not None else None
                    traj["t"].append(t)
                    traj["vid"].append(index[vid])
                    traj["pos_m"].append(pos)
                    traj["speed"].append(v)
                    traj["fear"].append(math.nan if k is None else float(out.fear[k]))
                    traj["level"].append(-1 if k is None else int(out.level[k]))
    except fatal as exc:
        raise sumo.failure(exc, t) from None
    collisions = plant.collisions
    measured_s = duration - sc.warmup_s
    mean = speeds_sum / speed_n if speed_n else 0.0
    var = speeds_sq / speed_n - mean * mean if speed_n else 0.0
    kinds = setup.kind_of
    ctl_ttc = [v for vid, v in min_ttc.items() if kinds.get(vid) == "ctl"]
    hum_ttc = [v for vid, v in min_ttc.items() if kinds.get(vid) != "ctl"]
    summary: dict[str, Any] = {
        "scenario": sc.name, "kind": sc.kind, "profile": prof.name, "controller": opts.controller,
        "penetration": opts.penetration, "seed": opts.seed, "duration_s": duration, "warmup_s": sc.warmup_s,
        "step_s": step, "backend": sumo.backend, "v2v": opts.v2v.enabled,
        "vehicles": len(names), "controlled": sum(1 for n in names if n in setup.controlled),   # that departed
        "collisions": len(collisions),
        "collisions_controlled": sum(1 for c in collisions if c["collider_kind"] == "ctl"),
        "collision_list": collisions[:50],
        "throughput_veh_h": passages / measured_s * 3600.0 if measured_s > 0 else 0.0,
        "mean_speed_mps": mean, "speed_var_m2ps2": max(var, 0.0),
        "stops_per_veh_h": stops / (veh_time / 3600.0) if veh_time else 0.0,
        "min_ttc_controlled_s": _quantiles(ctl_ttc), "min_ttc_human_s": _quantiles(hum_ttc),
        "ttc_below_2s_controlled": sum(1 for x in ctl_ttc if x < 2.0),
        "min_gap_controlled_m": min((g for vid, g in min_gap.items() if kinds.get(vid) == "ctl"), default=None),
        "max_decel_controlled_mps2": max((d for vid, d in max_decel.items() if kinds.get(vid) == "ctl"), default=0.0),
        "ring_length_m": L if ring else None,
        "sensor": sensors.counts,
    }
    if medium is not None:
        summary["v2v_counters"] = medium.counters()
    if sc.kind == "platoon":
        summary["platoon"] = _string_stability(sc, pl_min)
    arrays = {k: np.asarray(v) for k, v in traj.items()} if opts.record else {}
    return RunResult(summary=summary, traj=arrays, names=names)


def _quantiles(xs: list[float]) -> dict[str, float | int | None]:
    if not xs:
        return {"n": 0, "p5": None, "p50": None, "min": None}
    a = np.asarray(xs)
    return {"n": int(a.size), "p5": float(np.quantile(a, 0.05)), "p50": float(np.quantile(a, 0.5)),
            "min": float(a.min())}


def _string_stability(sc: Scenario, pl_min: dict[str, float]) -> dict[str, Any]:
    """Speed drop of each vehicle below the cruise speed; amplification along the platoon."""
    v0 = sc.desired_speed_mps
    lead_drop = v0 - pl_min.get("lead", v0)
    drops = [v0 - pl_min.get(f"f{i:02d}", v0) for i in range(1, sc.followers + 1)]
    ratios = [drops[0] / lead_drop if lead_drop > 0 else None] + [
        drops[i] / drops[i - 1] if drops[i - 1] > 1e-9 else None for i in range(1, len(drops))]
    finite = [r for r in ratios if r is not None]
    return {"leader_drop_mps": lead_drop, "drops_mps": drops,
            "amplification_last": drops[-1] / lead_drop if lead_drop > 0 else None,
            "max_step_ratio": max(finite) if finite else None,
            "string_stable": bool(finite) and max(finite) <= 1.0 + 1e-3}
