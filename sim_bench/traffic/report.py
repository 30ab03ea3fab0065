"""docs/traffic.md from the traffic study's rows: every number and every comparison computed here."""
from __future__ import annotations

import math
import os
import pathlib
from collections import defaultdict
from typing import Any

import numpy as np

from eeec.amygdala.appraisal import stopping_sight_distance
from sim_bench.campaign.markdown import table
from sim_bench.campaign import provenance

from .cosim import lane_lengths
from .networks import network_path
from .profiles import load_profile
from .scenarios import load_scenario

__all__ = ["write_report"]




def _f(v: Any, nd: int = 2) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{nd}f}"


def _ms(vals: list[float], nd: int = 1) -> str:
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    if not vals:
        return "–"
    if len(vals) == 1:
        return f"{vals[0]:.{nd}f}"
    return f"{np.mean(vals):.{nd}f} ± {np.std(vals, ddof=1):.{nd}f}"


def _pct(a: float, b: float) -> str:
    return "–" if not b else f"{100.0 * (a - b) / b:+.0f} %"


# string-stable: no follower's speed drop exceeds the one of the vehicle ahead (1 % for the noise)
STABLE_STEP_RATIO = 1.01


def group_runs(rows: list[dict[str, Any]]) -> dict[tuple[str, str, float], list[dict[str, Any]]]:
    """The ok rows by (scenario, controller, penetration): a row of the page's tables."""
    g: dict[tuple[str, str, float], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if "error" not in r:
            g[(r["scenario"], r["controller"], float(r["penetration"]))].append(r)
    return g


def _p5s(rs: list[dict[str, Any]], key: str) -> list[float]:
    return [r[key]["p5"] for r in rs if r[key]["p5"] is not None]


def _all_min_ttc(rs: list[dict[str, Any]], key: str) -> list[float]:
    return [r[key]["min"] for r in rs if r[key]["min"] is not None]


def _timespace(npz: pathlib.Path, title: str, out: pathlib.Path, ring_m: float, vmax: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = np.load(npz)
    # the speed field: mean speed of the vehicles in each (1 s, ring / 60) cell; white = nobody there
    t, x, v = d["t"], d["pos_m"], d["speed"]
    tb = np.arange(np.floor(t.min()), np.ceil(t.max()) + 1.0, 1.0)
    xb = np.linspace(0.0, ring_m, 61)
    vmax = max(float(np.percentile(v, 99.5)), 1e-3) if v.size else vmax   # the colours span what was driven
    total, _, _ = np.histogram2d(t, x, bins=(tb, xb), weights=v)
    count, _, _ = np.histogram2d(t, x, bins=(tb, xb))
    with np.errstate(invalid="ignore", divide="ignore"):
        field = np.where(count > 0, total / count, np.nan)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    sc = ax.imshow(field.T, origin="lower", aspect="auto", extent=(tb[0], tb[-1], 0.0, ring_m), cmap="RdYlGn",
                   vmin=0.0, vmax=vmax, interpolation="nearest")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position on the ring (m)")
    ax.set_ylim(0, ring_m)
    ax.set_title(title, fontsize=9)
    fig.colorbar(sc, ax=ax, label="speed (m/s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _ttc_plot(groups, scenario: str, out: pathlib.Path) -> bool:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data, labels = [], []
    for (s, c, p), rs in sorted(groups.items(), key=lambda x: (x[0][2], x[0][1])):
        if s != scenario:
            continue
        for key, who in (("min_ttc_human_s", "human"), ("min_ttc_controlled_s", c)):
            vals = [min(r[key]["min"], 30.0) for r in rs if r[key]["min"] is not None]
            if vals:
                data.append(vals)
                labels.append(f"{who}\np={p:g}")
    if not data:
        return False
    fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(data)), 3.6))
    ax.boxplot(data, tick_labels=labels, showfliers=True)
    ax.set_ylabel("min TTC of a vehicle (s, capped at 30)")
    ax.tick_params(axis="x", labelsize=7)
    ax.set_title(f"{scenario}: each vehicle's minimum time-to-collision", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def _platoon_plot(groups, out: pathlib.Path) -> bool:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    any_ = False
    for (s, c, p), rs in sorted(groups.items()):
        if s != "platoon":
            continue
        drops = np.array([r["platoon"]["drops_mps"] for r in rs], dtype=float)
        lead = float(np.mean([r["platoon"]["leader_drop_mps"] for r in rs]))
        ax.plot(range(0, drops.shape[1] + 1), [lead, *drops.mean(axis=0)], marker="o", label=c)
        any_ = True
    ax.set_xlabel("position in the platoon (0 = the leader)")
    ax.set_ylabel("speed drop (m/s)")
    ax.set_title("How the leader's speed drop travels down the platoon (mean over seeds)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return any_


def _profiles_section(w) -> None:
    w("## Profiles: how the appraisal scales with the platform\n")
    w("A profile (`sim_bench/traffic/profiles/*.toml`) is data: what the vehicle can do, what it senses with, "
      "SUMO's human drivers at that scale, and the controllers' parameters for it. The appraisal's yardstick is "
      "eq. 2's stopping sight distance, so it scales through its parameters: the reaction time t_r and the "
      "deceleration a it counts on give the required gap G(v) = margin + v t_r + v² / 2a; Distance = gap / horizon "
      "and Proximity (which falls to 0 a horizon beyond G) use the horizon; Speed = v / v_ref. The driving rules "
      "take the platform's cruise speed and brake.\n")
    body = []
    for name in ("prototype", "passenger"):
        p = load_profile(name)
        cfg = p.agent_config()
        a = cfg.appraisal
        g = a.margin_m + stopping_sight_distance(p.vehicle.v_max_mps, a.reaction_time_s, a.decel_mps2)
        body.append([name, f"{p.vehicle.v_max_mps:g} m/s",
                     f"{p.sensor.kind}, {p.sensor.max_range_m:g} m, every {1000 * p.sensor.period_s:.0f} ms",
                     f"{a.reaction_time_s:g} s", f"{a.decel_mps2:g} m/s²", f"{a.margin_m:g} m", f"{a.horizon_m:g} m",
                     f"{a.v_ref_mps:g} m/s", f"{g:.1f} m", f"{p.vehicle.brake_max_mps2:g} m/s²",
                     f"{p.vehicle.actuation_delay_s:g} s"])
    w(table(["profile", "top speed", "sensor", "t_r", "a (SSD)", "margin", "horizon", "v_ref", "G at top speed",
             "full brake", "actuation delay"], body))
    w("")


def _scenario_section(w, groups, sc_name: str, fig_dir: pathlib.Path, rel: str) -> list[str]:
    sc = load_scenario(sc_name)
    prof = load_profile(sc.profile)
    findings: list[str] = []
    keys = sorted((k for k in groups if k[0] == sc_name), key=lambda k: (k[2], k[1]))
    if not keys:
        return findings
    w(f"## {sc_name}: {sc.description}\n")
    dur = sorted({r["duration_s"] for k in keys for r in groups[k]})
    w(f"Profile `{sc.profile}`, {', '.join(f'{d:g}' for d in dur)} s per run, metrics after {sc.warmup_s:g} s; "
      f"{len(groups[keys[0]])} seeds per row. Collisions: new colliding pairs SUMO detected (all vehicles; in "
      "brackets those where the vehicle behind was one of ours). Throughput: vehicles passing a fixed point per "
      "hour. Stop-and-go: a vehicle falling below 2.5 % of the platform's top speed after being above 7.5 % "
      "(per vehicle-hour). Min TTC: each vehicle's smallest time-to-collision, p5 over the vehicles of a run, "
      "mean over runs.\n")
    body = []
    for k in keys:
        rs = groups[k]
        coll = sum(r["collisions"] for r in rs)
        ours = sum(r["collisions_controlled"] for r in rs)
        v2v = "on" if k[1].endswith("+v2v") else "off"
        vc = [r.get("v2v_counters") for r in rs if r.get("v2v_counters")]
        drop = (f"{sum(c['rx_malformed'] for c in vc)} / {sum(c['rx_unknown_sender'] for c in vc)} of "
                f"{sum(c['delivered'] + c['rogue_sent'] for c in vc)}") if vc else "–"
        body.append([f"{100 * k[2]:.0f} %", v2v, len(rs), f"{coll} ({ours})",
                     _ms([r["throughput_veh_h"] for r in rs], 0), _ms([r["mean_speed_mps"] for r in rs], 2),
                     _ms([math.sqrt(r["speed_var_m2ps2"]) for r in rs], 2), _ms([r["stops_per_veh_h"] for r in rs], 1),
                     _ms(_p5s(rs, "min_ttc_controlled_s"), 2), _ms(_p5s(rs, "min_ttc_human_s"), 2), drop])
    w(table(["EEEC share", "V2V", "runs", "collisions", "throughput (veh/h)", "mean speed (m/s)", "speed sd (m/s)",
             "stop-and-go (per veh-h)", "min TTC p5, ours (s)", "min TTC p5, humans (s)",
             "V2V dropped (malformed / unknown)"], body))
    w("")
    base = groups.get((sc_name, "eeec", 0.0))
    full = groups.get((sc_name, "eeec", max(k[2] for k in keys)))
    if base and full and full is not base:
        q0 = np.mean([r["throughput_veh_h"] for r in base])
        q1 = np.mean([r["throughput_veh_h"] for r in full])
        s0 = np.mean([math.sqrt(r["speed_var_m2ps2"]) for r in base])
        s1 = np.mean([math.sqrt(r["speed_var_m2ps2"]) for r in full])
        p1 = max(k[2] for k in keys)
        w(f"From 0 to {100 * p1:.0f} % EEEC vehicles the throughput goes from {q0:.0f} to {q1:.0f} veh/h "
          f"({_pct(q1, q0)}) and the speed spread from {s0:.2f} to {s1:.2f} m/s ({_pct(s1, s0)}).\n")
        if q1 < q0 * 0.95:
            why = ""
            if sc.kind == "ring":
                a = prof.agent_config(sc.desired_speed_mps).appraisal
                # at the speed the humans alone drive on this ring
                v = float(np.mean([r["mean_speed_mps"] for r in base]))
                need = a.margin_m + stopping_sight_distance(v, a.reaction_time_s, a.decel_mps2)
                length = full[0]["ring_length_m"] or 0.0
                human_len = float(prof.human.get("length", prof.vehicle.length_m))
                spacing = length / sc.vehicles - human_len
                why = (f"; the {prof.name} profile's required gap at the humans' {v:.2f} m/s is {need:.1f} m, "
                       + ("more" if need > spacing else "less") + f" than the {spacing:.1f} m between evenly "
                       "spread vehicles on this ring")
            v0 = np.mean([r["mean_speed_mps"] for r in base])
            v1 = np.mean([r["mean_speed_mps"] for r in full])
            findings.append(f"{sc_name}: EEEC vehicles lower the throughput ({q0:.0f} -> {q1:.0f} veh/h at "
                            f"{100 * p1:.0f} %; mean speed {v0:.2f} -> {v1:.2f} m/s){why}.")
        if s1 > s0 * 1.05:
            findings.append(f"{sc_name}: the speed spread grows with EEEC vehicles ({s0:.2f} -> {s1:.2f} m/s at "
                            f"{100 * p1:.0f} %).")
        # the first share above zero: what a few EEEC vehicles do to the humans' traffic
        first = min((k[2] for k in keys if k[2] > 0.0 and k[1] == "eeec"), default=None)
        if first is not None and first < p1:
            few = groups[(sc_name, "eeec", first)]
            sf = np.mean([math.sqrt(r["speed_var_m2ps2"]) for r in few])
            st0 = np.mean([r["stops_per_veh_h"] for r in base])
            stf = np.mean([r["stops_per_veh_h"] for r in few])
            qf = np.mean([r["throughput_veh_h"] for r in few])
            h0, hf = _p5s(base, "min_ttc_human_s"), _p5s(few, "min_ttc_human_s")
            if h0 and hf and np.mean(hf) < 0.5 * np.mean(h0):
                findings.append(f"{sc_name}: the humans' closest calls get closer with {100 * first:.0f} % EEEC "
                                f"vehicles among them (min TTC p5 {np.mean(h0):.2f} -> {np.mean(hf):.2f} s); "
                                f"ours keep {np.mean(_p5s(few, 'min_ttc_controlled_s')):.2f} s.")
            if sf < s0 * 0.8:
                findings.append(f"{sc_name}: {100 * first:.0f} % EEEC vehicles damp the humans' speed waves "
                                f"(speed sd {s0:.2f} -> {sf:.2f} m/s, stop-and-go {st0:.1f} -> {stf:.1f} per "
                                f"vehicle-hour), at a throughput of {qf:.0f} against {q0:.0f} veh/h.")
        ours = sum(r["collisions_controlled"] for k in keys for r in groups[k])
        if ours:
            findings.append(f"{sc_name}: {ours} collisions with one of our vehicles behind.")
    # time-space diagrams
    for k in keys:
        rs = groups[k]
        npz = [r.get("traj") for r in rs if r.get("traj")]
        if not npz:
            continue
        src = fig_dir.parent / "traj" / npz[0]
        if not src.exists():
            continue
        png = fig_dir / f"ts_{sc_name}_{k[1].replace('+', '_')}_p{k[2]:g}.png"
        _timespace(src, f"{sc_name}, {100 * k[2]:.0f} % EEEC, V2V {'on' if k[1].endswith('+v2v') else 'off'}, "
                   "seed 1 (colour: speed)", png, groups[k][0]["ring_length_m"] or 1.0,
                   max(sc.desired_speed_mps, 1e-3) if sc.desired_speed_mps < prof.vehicle.v_max_mps else
                   prof.vehicle.v_max_mps)
        w(f"![{png.stem}]({rel}/{png.name})")
    png = fig_dir / f"ttc_{sc_name}.png"
    if _ttc_plot(groups, sc_name, png):
        w(f"\n![min TTC]({rel}/{png.name})")
    w("")
    return findings


def _expression_section(w, groups, fig_dir: pathlib.Path, rel: str) -> list[str]:
    findings: list[str] = []
    w("## Fear expressed to neighbours (paper step 6a)\n")
    w("Each EEEC vehicle broadcasts its fear every step as a `FearBroadcast` datagram (`eeec.v2v`, the same bytes "
      "the vehicle sends by UDP multicast); the channel delays it, loses some, flips a bit in some and adds "
      "datagrams of a vehicle nobody knows. The vehicle directly behind the sender decodes it; malformed and "
      "unknown-sender datagrams are dropped and counted (the tables' last column). A follower's agent raises its "
      "stretched Likelihood factor to at least the expressed fear intensity (`[expression] likelihood_weight`); "
      "fear stays the product of the three factors, so the warning moves only a follower whose own Undesirability "
      "and Ig are up, that is within about a horizon of its required gap.\n")
    plat = sorted(k for k in groups if k[0] == "platoon")
    if plat:
        sc = load_scenario("platoon")
        w(f"### String stability: {sc.description}\n")
        w("Speed drop of each follower below the cruise speed; a platoon is string-stable when no follower drops "
          f"more than the vehicle ahead of it (max step ratio <= {STABLE_STEP_RATIO:g}). The anchor is Milanés et al. "
          "(2014): CACC (with the leader's communicated acceleration) attenuates what ACC amplifies; `sumo:ACC` and `sumo:CACC` "
          "are SUMO's own implementations of those two controllers, driving the same platoon.\n")
        body = []
        amp: dict[str, float] = {}
        for k in plat:
            rs = groups[k]
            pl = [r["platoon"] for r in rs]
            vals = [p["amplification_last"] for p in pl if p["amplification_last"] is not None]
            if vals:
                amp[k[1]] = float(np.mean(vals))
            stable = sum(1 for p in pl if p["max_step_ratio"] is not None and p["max_step_ratio"] <= STABLE_STEP_RATIO)
            body.append([k[1], len(rs), sum(r["collisions"] for r in rs), _ms([p["leader_drop_mps"] for p in pl], 2),
                         _ms([p["drops_mps"][-1] for p in pl], 2),
                         _ms([p["amplification_last"] for p in pl if p["amplification_last"] is not None], 2),
                         _ms([p["max_step_ratio"] for p in pl if p["max_step_ratio"] is not None], 2),
                         f"{stable}/{len(rs)}", _ms(_all_min_ttc(rs, "min_ttc_controlled_s"), 2),
                         _ms([r["min_gap_controlled_m"] for r in rs], 2)])
        w(table(["followers", "runs", "collisions", "leader drop (m/s)", "last follower's drop (m/s)",
                 "amplification (last / leader)", "max step ratio", "string-stable runs", "min TTC (s)",
                 "min gap (m)"], body))
        w("")
        if "eeec" in amp and "eeec+v2v" in amp:
            a0, a1 = amp["eeec"], amp["eeec+v2v"]
            verdict = ("attenuates it more" if a1 < a0 - 0.02 else "amplifies it more" if a1 > a0 + 0.02
                       else "changes it little")
            w(f"Fear expression {verdict}: the last follower's drop is {a1:.2f} x the leader's with V2V against "
              f"{a0:.2f} without.")
            if "sumo:CACC" in amp and "sumo:ACC" in amp:
                w(f" For the anchor, SUMO's CACC gives {amp['sumo:CACC']:.2f} and its ACC {amp['sumo:ACC']:.2f}.")
            w("\n")
            if a1 >= a0 - 0.02:
                findings.append(f"platoon: fear expression does not buy string stability the way CACC does "
                                f"(amplification {a0:.2f} -> {a1:.2f}; SUMO's CACC "
                                f"{amp.get('sumo:CACC', float('nan')):.2f}): a fear level is not the leader's "
                                "acceleration, and EEEC's rules brake at fixed rates.")
        for name in sorted(amp):
            rs = groups[("platoon", name, 1.0)]
            n_coll = sum(r["collisions"] for r in rs)
            if n_coll and not name.startswith("sumo:"):
                w(f"`{name}` collides {n_coll} times in {len(rs)} runs: it drives with the profile's "
                  f"{load_profile(sc.profile).vehicle.actuation_delay_s:g} s actuation delay and its sensor, as "
                  "every controller of ours does here; SUMO's own models (`sumo:`) act at once on exact gaps.\n")
                findings.append(f"platoon: our `{name}` baseline collides {n_coll} times in {len(rs)} runs "
                                "(with the profile's actuation delay and sensor).")
        png = fig_dir / "platoon_drops.png"
        if _platoon_plot(groups, png):
            w(f"![platoon]({rel}/{png.name})\n")
    # with and without V2V in traffic
    w("### With and without expression in traffic\n")
    body = []
    for (s, c, p), rs in sorted(groups.items()):
        if c != "eeec+v2v" or s == "platoon":
            continue
        off = groups.get((s, "eeec", p))
        if not off:
            continue
        body.append([s, f"{100 * p:.0f} %",
                     f"{sum(r['collisions'] for r in off)} → {sum(r['collisions'] for r in rs)}",
                     f"{_ms(_p5s(off, 'min_ttc_controlled_s'), 2)} → {_ms(_p5s(rs, 'min_ttc_controlled_s'), 2)}",
                     f"{_ms([math.sqrt(r['speed_var_m2ps2']) for r in off], 2)} → "
                     f"{_ms([math.sqrt(r['speed_var_m2ps2']) for r in rs], 2)}"])
    w(table(["scenario", "EEEC share", "collisions off → on", "min TTC p5 of ours off → on (s)",
             "speed sd off → on (m/s)"], body))
    w("")
    return findings


def _type2_section(w, t2: dict[str, Any]) -> list[str]:
    findings: list[str] = []
    if not t2:
        return findings
    w("## The paper's Type 2 setups in SUMO\n")
    w("A second, independent implementation of Type 2 (`sim_bench/traffic/type2.py`): the NetLogo torus as a "
      "51-patch SUMO ring (one per vehicle, since NetLogo's turtles pass through each other), a tick as one SUMO "
      "step of 0.682 s, SUMO integrating the speeds, the tick rules written again from the paper, the same seeds as "
      "our NetLogo re-implementation (`eeec experiment type2`) and the same fear agent.\n")
    body = []
    worst_d = worst_f = 0.0
    mismatch = []
    for r in t2["compare"]:
        worst_d, worst_f = max(worst_d, r["max_abs_distance_patches"]), max(worst_f, r["max_abs_fear"])
        if r["netlogo_collisions"] != r["sumo_collisions"]:
            mismatch.append(f"{r['rule']} setup {r['setup']}")
        body.append([r["rule"], r["setup"], r["reps"], f"{r['max_abs_distance_patches']:.4f}",
                     f"{r['max_abs_fear']:.4f}", f"{r['netlogo_fear_mean']:.3f} / {r['sumo_fear_mean']:.3f}",
                     f"{r['netlogo_distance_min']:.2f} / {r['sumo_distance_min']:.2f}",
                     f"{r['netlogo_collisions']} / {r['sumo_collisions']}"])
    # (the |Δ| bars are escaped by the table writer: before, they split the header into more cells)
    w(table(["bullet rule", "setup", "runs", "max |Δ distance| (patches)", "max |Δ fear|", "fear mean NetLogo / SUMO",
             "min distance NetLogo / SUMO", "collisions NetLogo / SUMO"], body))
    w("")
    lanes = lane_lengths(network_path("ring_netlogo"))
    ring = lanes["top_0"] + lanes["bot_0"] + lanes[":A_0_0"] + lanes[":B_0_0"]
    torus = 51 * 30.48
    w(f"The two implementations agree to {worst_d:.2g} patches ({worst_d * 30.48:.2g} m) in distance and "
      f"{worst_f:.2g} in fear over every tick of every run; "
      + (f"the collision counts differ in {', '.join(mismatch)}." if mismatch else "the collision counts are equal.")
      + f" SUMO's ring is {ring:.2f} m long (its network file) against the torus's 51 x 30.48 = {torus:.2f} m"
      + (", as much as the distance difference." if worst_d * 30.48 <= abs(ring - torus) + 1e-6 else
         f"; the distance differs by more than that ({worst_d * 30.48:.3f} m), so the difference is not the "
         "geometry alone."))
    w("SUMO's clock counts milliseconds (a tick is 0.682 s there, not 0.681818 s); the speed set in SUMO is a "
      "tick's distance over SUMO's step, so a tick moves the vehicles as far as NetLogo's `fd`.\n")
    if worst_d > 0.1:
        findings.append(f"type2: SUMO and the NetLogo re-implementation differ by up to {worst_d:.2f} patches.")
    cl = t2.get("closed_loop") or []
    if cl:
        w("### EEEC driving the bullet (passenger profile, radar), Table 7's target and speeds\n")
        w("The paper's bullet does not act on its fear (Type 2 is open loop). Here the EEEC agent drives it at "
          "10 Hz on one lane behind the random target, at Table 7's speeds (10-100 mph = 4.5-44.7 m/s, capped at "
          "the profile's 40 m/s), for the 100 ticks (68 s).\n")
        body = []
        by: dict[int, list[dict[str, Any]]] = defaultdict(list)
        for r in cl:
            by[r["setup"]].append(r)
        for s in sorted(by):
            rs = by[s]
            body.append([s, len(rs), sum(r["collisions"] for r in rs),
                         _f(min((r["min_gap_m"] for r in rs if r["min_gap_m"] is not None), default=None), 1),
                         _f(min((r["min_ttc_s"] for r in rs if r["min_ttc_s"] is not None), default=None), 2),
                         max(r["max_level"] for r in rs)])
        w(table(["setup", "runs", "collisions", "min gap (m)", "min TTC (s)", "highest level"], body))
        w("")
        n_coll = sum(r["collisions"] for r in cl)
        if n_coll:
            findings.append(f"type2 closed loop: {n_coll} collisions in {len(cl)} runs.")
    return findings


def write_report(rows: list[dict[str, Any]], t2: dict[str, Any], md_path: str | os.PathLike, out_dir: pathlib.Path,
                 command: str, wall_s: float, prov: provenance.Provenance | None = None) -> None:
    """The page. `prov`: the one code its rows come from (suite.rows_provenance); None: rows this code
    just ran."""
    prov = prov or provenance.current()
    md = pathlib.Path(md_path)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    rel = os.path.relpath(fig_dir, md.parent)
    lines: list[str] = []
    w = lines.append
    groups = group_runs(rows)
    errors = [r for r in rows if "error" in r]
    w("# EEEC in traffic: SUMO co-simulation\n")
    run_min = sum(r.get("wall_s", 0.0) for r in rows) / 60.0
    w(f"Generated by `{command}`. {provenance.head_line(prov)} ({wall_s / 60:.1f} min for this invocation; the runs took "
      f"{run_min:.1f} min of one core, a run resumed from the journal is not run again); every number below is "
      f"computed from the runs ({len(rows) - len(errors)} runs" + (f", {len(errors)} failed: listed at the end" if errors else "")
      + f"; rows in `{os.path.relpath(out_dir / 'runs.jsonl', md.parent)}`).\n")
    w("How a run works (`sim_bench/traffic/cosim.py`): SUMO (libsumo in-process) steps every 0.1 s; each controlled "
      "vehicle's leader gap and speed go through the profile's sensor model to a `Percept`, all EEEC vehicles are "
      "stepped in one batch call (`eeec.amygdala.batch`, the same decisions as the scalar agent), and the command's "
      "acceleration sets the vehicle's next speed. Controlled vehicles run with speedMode 0: SUMO applies our speed "
      "as it is and cannot rescue our controller; SUMO's collision detection stays on (physical contact), "
      "teleporting is off. Human drivers are SUMO's Krauss with sigma (ring, highway) or IDM (`ring_idm`); a share "
      "of them aggressive (short headway, hard accelerations and, on the highway, sudden brakes).\n")
    _profiles_section(w)
    findings: list[str] = []
    for name in ("ring", "ring_idm", "highway", "ring_proto"):
        findings += _scenario_section(w, groups, name, fig_dir, rel)
    findings += _expression_section(w, groups, fig_dir, rel)
    findings += _type2_section(w, t2)
    w("## Where EEEC loses or differs\n")
    if findings:
        for f in findings:
            w(f"- {f}")
    else:
        w("- Nothing in these runs: no collision of ours, no throughput or stability loss beyond 5 %.")
    w("")
    if errors:
        w("## Failed runs\n")
        for r in errors:
            w(f"- `{r['key']}`: {r['error']}")
        w("")
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text("\n".join(lines) + "\n")
