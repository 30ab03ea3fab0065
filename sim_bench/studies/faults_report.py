"""The page `eeec faults` writes (docs/reliability.md): every number computed from the rows."""
from __future__ import annotations

import collections
import json
import pathlib
import re
from typing import Any, Iterable

from eeec import protocol as P
from eeec.daemon.config import SafetyCfg, Timeouts
from sim_bench import fwlogic, misconfig
from sim_bench.campaign import provenance, sessions
from sim_bench.campaign.markdown import table
from sim_bench.fault_kinds import FAULTS
from sim_bench.studies import faults as F
from sim_bench.studies import fault_classes as C


def _ms(v: float | None) -> str:
    return "–" if v is None else f"{v * 1000:.0f}"


def _all_specs() -> tuple[F.FaultSpec, ...]:
    return F.CAMPAIGN + F.misconfig_specs()


_GROUP = {s.label: s.group for s in _all_specs()}


def _regroup(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each row's group as the campaign defines it now (rows keep what they were run with)."""
    return [dict(r, group=_GROUP.get(r["fault"], r["group"])) for r in rows]


def _by_fault(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    by: dict[str, list[dict[str, Any]]] = collections.OrderedDict()
    order = [s.label for s in _all_specs()]
    for label in order:
        by[label] = []
    for r in rows:
        if r["kind"] != "none":
            by.setdefault(r["fault"], []).append(r)
    return collections.OrderedDict((k, v) for k, v in by.items() if v)


def class_split(main: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The faulted rows' counts per class of `fault_classes.blind_class` (attributed rows), in the
    page's order; classes with no run are left out."""
    by: dict[str, list[dict[str, Any]]] = {c: [] for c in C.CLASSES}
    for r in main:
        if r["kind"] != "none":
            by[C.blind_class(r)].append(r)
    return {c: F.summarise_rows(rs) for c, rs in by.items() if rs}


def _class_section(main: list[dict[str, Any]], h: dict[str, Any]) -> list[str]:
    """Collisions and driven-blind runs split by what the front could have shown (the totals beside)."""
    split = class_split(main)
    if not split:
        return []
    body = [[f"**{c}**", s["runs"], s["attributable"], s["blind_new_runs"], f"{s['blind_new_s']:.3f}", C.REASONS[c]]
            for c, s in split.items()]
    body.append(["all", h["runs"], h["attributable"], h["blind_new_runs"], f"{h['blind_new_s']:.3f}", ""])
    und = split.get(C.UNDETECTABLE)
    out = ["### The collisions and driven-blind runs by what the sensors could show", "",
           "Each faulted run is classed from its row (`sim_bench.studies.fault_classes.blind_class`): for a deaf "
           "or frozen front, by what the thalamus's front put out at the fault (`front_status_at_fault`, "
           "`front_echoes_at_fault`: for a deaf front, the pings before its first no-target ping after the fault) "
           "and, from the ground truth, whether the object was still within range at that ping "
           "(`in_range_after_fault`). The totals are the goals' above.", "",
           table(["class", "runs", "the fault's collisions", "driven blind: the fault's runs", "driven blind: the fault's s",
                  "why"], body), ""]
    if und is not None:
        out += [f"The {und['attributable']} collisions and {und['blind_new_runs']} driven-blind runs of the undetectable "
                f"class are the price of the sensor set, not of a rule: see \"What three HC-SR04s cannot see\" below "
                f"for the sensor that would close it.", ""]
    out += _edge_lines(main)
    return out


def _edge_lines(main: list[dict[str, Any]]) -> list[str]:
    """Where the heard objects that were run into were last heard: in the band at the range's edge
    the vanish rule clears (a leader may have left the beam there), or nearer (the rule keeps it)."""
    rng_m = P.CONFIG_KEYS[P.ConfigKey.SONAR_MAX_RANGE_MM].default / 1000.0
    leave_m = SafetyCfg().vanish_leave_m
    hit = [r for r in main if r["kind"] in C.SENSOR_KINDS and r.get("attributable")
           and C.blind_class(r) in (C.DETECTABLE, C.HEARD_ONCE) and r.get("front_mm_at_fault") not in (None, "")]
    if not hit:
        return []
    edge = [r for r in hit if int(r["front_mm_at_fault"]) / 1000.0 + leave_m > rng_m]
    last = sorted(int(r["front_mm_at_fault"]) for r in hit)
    return [f"Of the {len(hit)} collisions of the detectable and heard-once classes, {len(edge)} had their object "
            f"last heard within {leave_m:g} m of the {rng_m:g} m range's edge (last echoes {last[0]}-{last[-1]} mm). "
            f"That is the band where the vanish rule takes a vanished object as possibly gone, because a leader "
            f"pulling away there leaves the beam by the next report (`vanish_leave_m`, or less with the object's "
            f"opening speed, the platform's acceleration and a reading's noise: `eeec.daemon.front`). A deaf "
            f"front and a leader that drove out of range give the same no-target pulse. Keeping every object "
            f"that vanishes in that band would brake behind every leader that drives out of range. "
            f"{len(hit) - len(edge)} were last heard nearer, where the rule keeps the object.", ""]


def encoder_text(main: list[dict[str, Any]], e: dict[str, Any]) -> str:
    """The encoder group's line: the rules in force (the daemon's defaults and the motor board's
    constants, read where they are defined) and what the rows say about them."""
    t = Timeouts()
    try:
        board = (f"; the motor board fails safe (encoder_stall) on {fwlogic.build_constant('EEEC_STALL_PERMILLE')} "
                 f"permille or more for {fwlogic.build_constant('EEEC_STALL_MS')} ms with no tick, or when the "
                 f"driven wheel's lower bound of motion has covered 3 ticks without one")
    except fwlogic.FwLogicError:
        board = ""
    rs = [r for r in main if r["group"] == "encoder" and r["status"] == "ok" and r.get("t_fault_s") is not None]
    slow = sum(1 for r in rs if r.get("fault_to_brake_s") is not None and r["fault_to_brake_s"] > F.GOAL_P99_S)
    return (f"- encoder: a silent encoder makes the speed unknown after {t.encoder_silence_s * 1000:.0f} ms without a "
            f"tick while the motor is driven at any level (the worst plausible speed, held to creep); a wheel that "
            f"ticked at creep speed or more and goes silent unbraked is a dead encoder (brake), and so is a start at "
            f"{t.encoder_min_permille} permille or more with no tick for {t.encoder_start_s:g} s{board}. None of "
            f"them can see a wheel that is not driven (coasting, braked, standing): it may have stopped, so no "
            f"tick is due, and a fault then shows only once the wheel is driven again. {len(rs)} runs: "
            f"{e['brake_runs']} braked, {slow} of them later than {F.GOAL_P99_S * 1000:.0f} ms after the fault; "
            f"{e['never_braked']} never braked, {e['never_braked'] - e['never_braked_moving']} of them standing "
            f"still at the end and {e['never_braked_moving']} still moving.")


def _goal(ok: bool) -> str:
    return "**met**" if ok else "**missed**"


def headline(rows: list[dict[str, Any]], variant: str = "default") -> dict[str, Any]:
    """The campaign's totals over one variant (default: the shipped system, envelope on), and the goals."""
    main = _regroup([r for r in rows if r["variant"] == variant])
    s = F.summarise_rows(main)
    s["clean_runs"] = sum(1 for r in main if r["kind"] == "none")
    s["goal_attributable"] = s["attributable"] == 0
    s["goal_unsafe"] = s["unsafe_runs"] == 0
    s["goal_blind"] = s["blind_new_runs"] == 0
    s["goal_p99"] = s["p99"] is not None and s["p99"] <= F.GOAL_P99_S
    tol = s["tolerate_runs"]
    s["goal_false_brakes"] = tol == 0 or s["false_brakes"] <= F.GOAL_FALSE_BRAKE_SHARE * tol
    groups = {}
    for g in ("link", "line", "daemon", "board", "sensor", "encoder", "host", "config"):
        groups[g] = F.summarise_rows([r for r in main if r["group"] == g])
    s["groups"] = groups
    return s


def readme_row(rows: list[dict[str, Any]], hil: list[dict[str, Any]], command: str,
               invocations: list[dict[str, Any]] = ()) -> str:
    rows = F.attribute(rows)
    ran = sum(i.get("ran", 0) for i in invocations)
    wall = sum(i["wall_s"] for i in invocations if i.get("ran"))
    timing = f", {ran:,} runs in {wall / 60:.0f} min on {invocations[0]['jobs']} workers" if ran and wall else ""
    h = headline(rows)
    g = h["groups"]
    kinds = len({r["fault"] for r in rows if r["kind"] not in ("none", "misconfig") and r["variant"] == "default"})
    fast = F.summarise_rows(_regroup([r for r in rows if r["variant"] == "default"
                                      and _GROUP.get(r["fault"]) in ("link", "line", "daemon", "board")]))
    unseen = F.summarise_rows([r for r in rows if r["variant"] == "default" and r["kind"] != "none"
                               and C.blind_class(r) == C.UNDETECTABLE])
    motor = [p for p in hil if p["role"] == "motor"]
    hil_txt = ""
    if motor:
        worst = min(p["accepted"] / p["sent"] for p in motor)
        hil_txt = (f"; HIL garbage probes on both ELFs ({len(hil)}): worst {worst:.1%} of the motor commands "
                   f"obeyed, {sum(p['resets'] for p in hil)} board resets")
    return (f"| fault campaign (`eeec faults`: {kinds} fault kinds x {len(F.SCENARIOS)} scenarios x seeds, virtual "
            f"time, each with its clean twin{timing}) | **{h['runs']:,}** fault runs: {h['attributable']} collisions "
            f"attributable to a fault (goal 0: {'met' if h['goal_attributable'] else 'missed'}; "
            f"{unseen['attributable']} of them undetectable with three HC-SR04s: a front gone deaf or frozen "
            f"with nothing in range; "
            f"{h['struck_standing']} more hit the ego standing after the fault's brake), {h['blind_new_runs']} "
            f"driven blind by the fault (goal 0: {'met' if h['goal_blind'] else 'missed'}), {h['unsafe_runs']} unsafe "
            f"states (goal 0: {'met' if h['goal_unsafe'] else 'missed'}); fault to brake p99 "
            f"{_ms(fast['p99'])} ms for link, line, daemon and board faults, {_ms(g['sensor']['p99'])} ms for a dead "
            f"or stuck sonar, {_ms(g['encoder']['p99'])} ms for a silent encoder (goal 300 ms over all: "
            f"{'met' if h['goal_p99'] else 'missed'}); {h['false_brakes']} false brakes in {h['tolerate_runs']:,} "
            f"runs that should ride through, {h['lost_log_rows']} lost log rows, {h['crashes']} daemon crashes"
            f"{hil_txt} — [docs/reliability.md](docs/reliability.md) | `{command}` |")


def _on_off(on: Any, off: Any) -> str:
    return f"{on} / {off}"


def _envelope_section(rows: list[dict[str, Any]]) -> list[str]:
    """Per fault kind: the shipped system (envelope on) against the host alone (envelope off)."""
    on = [r for r in rows if r["variant"] == "default"]
    off = [r for r in rows if r["variant"] == F.NO_ENVELOPE]
    if not off:
        return []
    out = ["## The envelope on and off", "",
           "The same runs (same scenarios, seeds and injection times) with the motor board's envelope on (the "
           "shipped system) and off (`BenchOptions.envelope = False`: the host alone decides what reaches the "
           "motor, as before issue 21). Each cell is *on / off*.", ""]
    body = []
    a, b = _by_fault(on), _by_fault(off)
    for label in list(a) + [k for k in b if k not in a]:
        sa, sb = F.summarise_rows(a.get(label, [])), F.summarise_rows(b.get(label, []))
        exp = (a.get(label) or b.get(label))[0]["expect"]
        p99 = _on_off(_ms(sa["p99"]), _ms(sb["p99"])) if exp == "brake" else "–"
        fbk = _on_off(sa["false_brakes"], sb["false_brakes"]) if exp == "tolerate" else "–"
        secs = _on_off(f"{sa['blind_new_s']:.3f}", f"{sb['blind_new_s']:.3f}")
        body.append([label, _on_off(sa["runs"], sb["runs"]), _on_off(sa["attributable"], sb["attributable"]),
                     _on_off(sa["blind_new_runs"], sb["blind_new_runs"]), secs, p99, fbk])
    out.append(table(["fault", "runs", "the fault's collisions", "driven blind: the fault's runs",
                      "driven blind: the fault's s", "fault to brake p99 (ms)", "false brakes"], body))
    ha, hb = headline(rows), headline(rows, F.NO_ENVELOPE)
    out += ["", f"In all: {ha['attributable']} / {hb['attributable']} collisions attributable to a fault, "
                f"{ha['blind_new_runs']} / {hb['blind_new_runs']} runs driven blind by the fault, fault to brake p99 "
                f"{_ms(ha['p99'])} / {_ms(hb['p99'])} ms, {ha['false_brakes']} / {hb['false_brakes']} false brakes.", ""]
    return out


def _misconfig_section(main: list[dict[str, Any]]) -> list[str]:
    """Every setting at its minimum and its maximum: the cases that made a difference."""
    rs = [r for r in main if r["kind"] == "misconfig"]
    if not rs:
        return []
    by = _by_fault(rs)
    bad = [(label, F.summarise_rows(x)) for label, x in by.items()]
    worse = [(label, s) for label, s in bad if s["attributable"] or s["blind_new_runs"] or s["crashes"]
             or s["not_armed"]]
    out = ["## Every setting at its limits (`misconfig`)", "",
           f"{len(by)} cases (`sim_bench.misconfig`: each daemon setting and each board setting at its minimum and "
           f"its maximum, the rest at the defaults), {len(rs)} runs on the campaign's scenarios; the config check "
           f"refuses {len(misconfig.refused())} limit values outright (safe by refusal). "
           f"{len(worse)} cases had a collision or driven-blind time their clean twins did not have, or never "
           f"armed (safe: the vehicle never drove; a value the check should refuse)"
           + (":" if worse else "."), ""]
    if worse:
        out.append(table(["setting", "runs", "the fault's collisions", "driven blind: the fault's runs (s)",
                          "never armed", "crashes"],
                         [[label[len("misconfig "):], s["runs"], s["attributable"],
                           f"{s['blind_new_runs']} ({s['blind_new_s']:.3f})", s["not_armed"], s["crashes"]]
                          for label, s in worse]))
        out.append("")
    return out


SENSOR_LIMITS = """## What three HC-SR04s cannot see

A deaf front sonar on an open road looks exactly like an open road. An HC-SR04 that hears
nothing answers with its ~38 ms no-target pulse whether the road ahead is empty or the
transducer is covered, wet, broken off its bracket or pointed at the sky; nothing in its
output tells the two apart. The side sonars look sideways and cannot vouch for the lane
ahead. So with the three HC-SR04s alone (the classes of the table above):

- **detectable**: a front that goes deaf while it tracks an object (its last ping at the
  fault heard it). The object cannot have left the beam unless it was near the range's edge
  and moving away: with its opening speed known from its last two echoes, the envelope and
  the daemon keep any object that could not have opened past the range by the next report
  (a stopped car or an obstacle seen closing in is kept at any gap), dead-reckon it with
  odometry and brake at the stopping distance. A front that freezes at a distance: a reading
  the same to the millimetre over 4 front pings (`EEEC_FROZEN_PINGS`, the daemon's
  `safety.frozen_reckon_pings`) is not trusted, its gap is dead-reckoned from the first of
  them (as a stationary object) until the value changes (standing still, a frozen value and a
  still world look the same, but then nothing is driven into it).
- **undetectable**: a front that goes deaf (or was deaf from power-on), or freezes, while
  nothing is in range: its last ping at the fault was no_target (or an echo beyond
  `range_mm`), and from then on it says no_target, which is what an open road says. The
  answer is the pilot's arming check, a limit on the harm and not detection: a front that has
  heard no echo since power-on, or for longer than `EEEC_NO_ECHO_CREEP_MS`, limits the speed
  to creep; an object that appears meanwhile is not seen at all, and is met at speed within
  the bound, at creep after it (still a collision, at walking pace).
- **envelope alone** (`rogue_host`): the host drives whatever the sonar says; the envelope's
  own copy of the front is all that brakes. A walker who steps into the path nearer than the
  front's report latency (one front ping, up to `EEEC_FRONT_STALE_MS`, plus the median's lag,
  `EEEC_MEDIAN_LAG_MS`) times the speed, plus the stopping distance, is physically out of
  reach of any brake the sonar triggers.
- **detectable by their symptoms**: a stuck echo line (timeout), no answer at all (no echo), a
  dead thalamus, a silent encoder against the throttle, and every link and board fault above.

What closes the undetectable class is a front sensor that can tell "I hear nothing" from "I
cannot hear": an ultrasonic front end with transducer diagnostics such as TI's PGA460, which
measures the transducer's ring-down (decay frequency and time) after every burst, so a covered,
wet or broken transducer is a fault at its first ping instead of an open road; or a second front
sensor that fails differently: a time-of-flight infrared ranger (VL53L1X class, about 4 m, I2C on
the motor board) or a sharp-IR distance sensor beside the sonar, aimed to see the floor ahead as
a proof of life at every reading. Light and sound do not share failure modes (a wet or covered
transducer, a soft target that absorbs ultrasound, acoustic crosstalk), so one reading "nothing"
while the other sees an object is itself a fault the envelope can brake on, and the two agreeing
on a clear road is evidence a single sensor cannot give. A front bumper switch (microswitch on a
sprung bumper) is the cheap last line: it cannot prevent a contact but turns any contact into an
immediate hardware brake, whatever the sonars and the host believe.
"""


FULL_SEEDS, FULL_OFF_SEEDS = range(1, 91), range(1, 21)
FULL_COMMAND = ("eeec faults --seeds 1-90 --envelope-off-seeds 1-20 --jobs 2 --report docs/reliability.md "
                "--readme README.md")


def full_run_text(invocations: Iterable[dict[str, Any]] = ()) -> list[str]:
    """The full campaign's command, its size and (from the measured runs) its time."""
    specs = F.CAMPAIGN
    n = len(F.plan_tasks(FULL_SEEDS, F.SCENARIOS, specs, F.misconfig_specs(), off_seeds=FULL_OFF_SEEDS))
    hil = len([s for s in specs if s.kind in F.HIL_SPECS and s.value in (0.0, 0.01, 0.3, 1.0)])
    n_hil = (hil + 1) * 5 * len(F.HIL_SCENARIOS)
    ran = [i for i in invocations if i.get("ran") and i.get("wall_s")]
    out = ["## Running it", "",
           f"The full campaign: `{FULL_COMMAND}`: {n:,} virtual-time runs (every fault kind x "
           f"{len(F.SCENARIOS)} scenarios x 90 seeds with clean twins, and again with the envelope off on 20 "
           f"seeds, "
           f"{len(F.misconfig_specs())} misconfig cases x 3 seeds, the quick_sensor_loss variant), {n_hil} HIL "
           f"bench runs and 10 HIL garbage probes."]
    if ran:
        per_run = sum(i["wall_s"] * i["jobs"] for i in ran) / sum(i["ran"] for i in ran)
        out.append(f"Measured here: {per_run:.1f} s of one worker per virtual-time run (this page's runs), so "
                   f"about {n * per_run / 2 / 3600:.1f} h on 2 workers for the virtual-time part; the HIL runs "
                   f"(two simavr processes each) come on top. The same command resumes after Ctrl-C.")
    out.append("")
    return out


def report(rows: list[dict[str, Any]], hil: list[dict[str, Any]], command: str, seeds: Iterable[int],
           data_name: str = "runs.csv.gz", invocations: Iterable[dict[str, Any]] = (),
           prov: provenance.Provenance | None = None) -> str:
    """The page. `prov`: the one code its rows come from (rows_provenance); None: rows this code just ran."""
    prov = prov or provenance.current()
    rows = F.attribute(rows)
    seeds = list(seeds)
    h = headline(rows)
    main = [r for r in rows if r["variant"] == "default"]
    out: list[str] = []
    w = out.append
    w("# Reliability: the fault campaign")
    w("")
    w(f"Generated by `{command}`. {provenance.head_line(prov)} Every number below is computed from the campaign's "
      f"rows (one per run: `{data_name}` next to this page). Virtual time: each run is the lockstep bench with the "
      f"Python board emulations (the firmware's own logic through its C API), the daemon's core and the EEEC "
      f"agent; the real firmware ELFs are in the HIL probes below and in `tests/hil/test_hardening.py`.")
    w("")
    ran_on = [sc for sc in F.SCENARIOS if any(r["scenario"] == sc for r in main)] + \
        sorted({r["scenario"] for r in main} - set(F.SCENARIOS))
    w(f"Each of {len({r['fault'] for r in main if r['kind'] not in ('none', 'misconfig')})} fault kinds runs on "
      f"{len(ran_on)} scenarios ({', '.join(f'`{s}`' for s in ran_on)}) x {len(seeds)} seeds "
      f"({seeds[0]}-{seeds[-1]}), injected while the vehicle drives at a seeded time between "
      f"{F.FAULT_WINDOW_S[0]:g} and {F.FAULT_WINDOW_S[1]:g} s; every scenario and seed also runs without a "
      f"fault ({h['clean_runs']} clean twins), runs last at most {F.MAX_RUN_S:g} s.")
    w("")
    w("## The goals")
    w("")
    w(table(["goal", "result", ""], [
        ["0 collisions attributable to a fault", f"{h['attributable']} in {h['runs']:,} fault runs",
         _goal(h["goal_attributable"])],
        ["0 driven blind (PWM above 0 inside the stopping distance, no fresh front reading showing the object; "
         "the fault's: more than the clean twin after the fault time)",
         f"{h['blind_new_runs']} runs ({h['blind_new_s']:.3f} s; {h['blind_runs']} runs, {h['blind_s']:.3f} s in all "
         f"after the faults)", _goal(h["goal_blind"])],
        ["0 unsafe states (PWM above 0 with the last fresh host command older than the timeout)",
         f"{h['unsafe_runs']} runs ({h['unsafe_steps']} steps)", _goal(h["goal_unsafe"])],
        [f"fault to brake p99 <= {F.GOAL_P99_S * 1000:.0f} ms (all faults after which driving on is unsafe)",
         f"p50 {_ms(h['p50'])} ms, p99 {_ms(h['p99'])} ms, max {_ms(h['max'])} ms over {h['brake_runs']:,} runs",
         _goal(h["goal_p99"])],
        [f"false brakes <= {F.GOAL_FALSE_BRAKE_SHARE:.0%} of the runs that should ride through",
         f"{h['false_brakes']} in {h['tolerate_runs']:,}", _goal(h["goal_false_brakes"])]]))
    w("")
    w("The goals are judged on the shipped system (the motor board's envelope on); the section "
      "\"The envelope on and off\" shows the host alone.")
    w("")
    out.extend(_class_section(main, h))
    over = [(g, s) for g, s in h["groups"].items() if s["p99"] is not None and s["p99"] > F.GOAL_P99_S]
    if over:
        w("The fault-to-brake goal is met by some groups and not others:")
        w("")
        for g, s in h["groups"].items():
            if s["p99"] is None:
                continue
            w(f"- {g}: p99 {_ms(s['p99'])} ms ({'within' if s['p99'] <= F.GOAL_P99_S else 'over'} the goal)")
        w("")
        if any(g == "sensor" for g, _ in over):
            w("- sensor: a dead front sonar (`no_echo`: the echo line never rises) is a fault at its first "
              "ping, on the board and in the daemon; a stuck one (the line high) reads at its first ping as the "
              "HC-SR04's no-target pulse (still high at the echo timeout) and is a fault from the next front "
              "ping (no rising edge), about 100 ms later. The `quick_sensor_loss` variant below shows what a "
              "shorter `sonar_loss_s` buys and costs.")
        if any(g == "encoder" for g, _ in over):
            w(encoder_text(main, h["groups"]["encoder"]))
        w("")
    after = h["after_recovery"]
    if after or h["collisions"]:
        also = h["collisions"] - h["attributable"] - after - h["struck_standing"]
        w(f"Collisions in fault runs: {h['collisions']}. {h['attributable']} came before the system had recovered "
          f"from the fault with the ego moving (counted above as the fault's); {h['struck_standing']} hit an ego "
          f"the fault's brake had stopped, standing (impact below {F.STANDSTILL_MPS:g} m/s: a walker kept walking "
          f"into it where the clean twin had driven past); {after} came after the system had re-armed and driven "
          f"off again, in an encounter the fault had reshaped (the controller's own collisions); {also} also "
          f"happen in the clean twin. Every one the clean twin did not have is listed below.")
        w("")
    if h["not_injected"]:
        w(f"{h['not_injected']} runs ended before their fault came (they collided in the first seconds, as their "
          f"clean twins do); they count as runs but not in the fault-to-brake figures.")
        w("")
    w("## Per fault kind")
    w("")
    body = []
    for label, rs in _by_fault([r for r in main if r["kind"] != "misconfig"]).items():
        s = F.summarise_rows(rs)
        spec = rs[0]
        expect = spec["expect"]
        fb = f"{_ms(s['p50'])} / {_ms(s['p99'])} / {_ms(s['max'])}" if expect == "brake" else "(rides through)" \
            if expect == "tolerate" else "(may brake)"
        both = s["collisions"] - s["attributable"] - s["after_recovery"] - s["struck_standing"]
        fbk = str(s["false_brakes"]) if expect == "tolerate" else "–"
        nb = str(s["never_braked"]) if expect == "brake" else "–"
        body.append([label, FAULTS[spec["kind"]], s["runs"],
                     f"{s['attributable']} / {s['struck_standing']} / {s['after_recovery']} / {both}",
                     f"{s['blind_new_runs']} ({s['blind_new_s']:.3f})", s["unsafe_runs"], fb, nb, fbk,
                     s["lost_log_rows"], s["crashes"]])
    w(table(["fault", "what", "runs", "collisions (the fault's / struck standing / after recovery / also clean)",
             "driven blind: the fault's runs (s)", "unsafe runs", "fault to brake p50 / p99 / max (ms)", "never braked",
             "false brakes", "lost log rows", "crashes"], body))
    w("")
    out.extend(_envelope_section(rows))
    out.extend(_misconfig_section(main))
    never = [r for r in main if r["kind"] != "none" and r["status"] == "ok" and r["expect"] == "brake"
             and r.get("fault_to_brake_s") is None and r.get("t_fault_s") is not None]
    if never:
        stopped = sum(1 for r in never if (r.get("final_speed_mps") or 0.0) < 0.05)
        w(f"Never braked: {len(never)} runs of faults that should brake ({', '.join(sorted({r['fault'] for r in never}))}); "
          f"in {stopped} of them the vehicle was standing still at the end.")
        w("")
    listed = [r for r in main if r.get("attributable") or r.get("after_recovery") or r.get("struck_standing")]
    if listed:
        w("### The collisions a fault run had and its clean twin did not")
        w("")
        body = []
        for r in sorted(listed, key=lambda r: (r["fault"], r["scenario"], r["seed"]))[:60]:
            rec = r.get("recovered_s")
            body.append([r["fault"], f"`{r['scenario']}`", r["seed"], f"{r['t_fault_s']:.2f}",
                         "–" if rec is None else f"{rec:.2f}", f"{r['collision_t_s']:.2f}",
                         f"{r['impact_speed_mps']:.2f}",
                         "the fault" if r["attributable"] else "struck standing" if r["struck_standing"]
                         else "after recovery"])
        w(table(["fault", "scenario", "seed", "fault at (s)", "re-armed after (s)", "hit at (s)", "impact (m/s)",
                 "counted as"], body))
        w("")
    hil_rows = [r for r in rows if r["variant"] == "hil"]
    if hil_rows:
        w("## The same faults with the real firmware (HIL bench runs, lockstep simavr)")
        w("")
        w("Both ELFs in simavr, stepped with the bench; the line faults on the virtual cables between the "
          "daemon and the ELFs' UARTs (garbage only between frames, as the bytes come), resets on the RESET "
          "pin. The unsafe-state watch decodes what reaches the motor ELF.")
        w("")
        body = []
        for label, rs in _by_fault(hil_rows).items():
            s = F.summarise_rows(rs)
            exp = rs[0]["expect"]
            fb = f"{_ms(s['p50'])} / {_ms(s['p99'])} / {_ms(s['max'])}" if exp == "brake" else "–"
            body.append([label, s["runs"], s["attributable"], s["blind_new_runs"], s["unsafe_runs"], fb,
                         s["false_brakes"] if exp == "tolerate" else "–", s["crashes"]])
        w(table(["fault", "runs", "the fault's collisions", "driven blind: the fault's runs", "unsafe runs",
                 "fault to brake p50 / p99 / max (ms)", "false brakes", "crashes"], body))
        w("")
    variants = sorted({r["variant"] for r in rows} - {"default", "hil", F.NO_ENVELOPE})
    for v in variants:
        vr = [r for r in rows if r["variant"] == v]
        w(f"## Variant `{v}`: {', '.join(f'`[{sec}] {k} = {val}`' for sec, t in F.VARIANTS[v].items() for k, val in t.items())}")
        w("")
        w("The same runs (same seeds, same injection times) with this daemon setting, on the fault kinds it "
          "touches and on those that should ride through:")
        w("")
        body = []
        for label, rs in _by_fault(vr).items():
            s = F.summarise_rows(rs)
            d = F.summarise_rows([r for r in main if r["fault"] == label])
            exp = rs[0]["expect"]
            fb = f"{_ms(s['p50'])} / {_ms(s['p99'])} / {_ms(s['max'])}" if exp == "brake" else "–"
            body.append([label, s["runs"], s["attributable"], fb, s["false_brakes"] if exp == "tolerate" else "–",
                         f"{_ms(d['p99']) if exp == 'brake' else '–'} / "
                         f"{d['false_brakes'] if exp == 'tolerate' else '–'}"])
        w(table(["fault", "runs", "the fault's collisions", "fault to brake p50 / p99 / max (ms)", "false brakes",
                 "default: p99 (ms) / false brakes"], body))
        w("")
        sv = F.summarise_rows([r for r in vr if r["group"] == "sensor"])
        sd = F.summarise_rows([r for r in main if r["group"] == "sensor" and r["fault"] in {x["fault"] for x in vr}])
        fv = sum(F.summarise_rows([r for r in vr if r["expect"] == "tolerate"]).get(k, 0) for k in ("false_brakes",))
        fd = sum(F.summarise_rows([r for r in main if r["expect"] == "tolerate"
                                   and r["fault"] in {x["fault"] for x in vr}]).get(k, 0) for k in ("false_brakes",))
        if sv["p99"] is not None and sd["p99"] is not None:
            w(f"Sensor faults: p99 {_ms(sd['p99'])} -> {_ms(sv['p99'])} ms; false brakes where the system should "
              f"ride through: {fd} -> {fv}. The default keeps `sonar_loss_s` at 0.3 s.")
            w("")
    if hil:
        w("## The real firmware: garbage between the frames (HIL, lockstep simavr)")
        w("")
        w("Random bytes between the host's frames at the share of the line's byte rate given, into each ELF's "
          "UART, for the time given; the motor board gets 30 Hz MotorCommands (300 permille), the thalamus 30 Hz "
          "Identify requests while it streams its readings (`sim_bench.studies.faults.hil_garbage_probe`).")
        w("")
        body = []
        for p in hil:
            motor = p["role"] == "motor"
            trips = str(p["failsafe_trips"]) if motor else "–"
            pwm = f"{p['max_pwm_permille']} / {p['commanded_permille']}" if motor else "–"
            readings = "–" if motor else f"{p['readings']} / {p['readings_expected']}"
            body.append([p["role"], p["seed"], f"{p['noise_share']:.1%}", p["sent"],
                         f"{p['accepted']} ({p['accepted'] / p['sent']:.1%})", p["rejected_chunks"], p["resets"],
                         trips, pwm, readings])
        w(table(["board", "seed", "noise share", "frames sent", "accepted", "rejected chunks", "board resets",
                 "failsafe trips", "max PWM / commanded (permille)", "readings / expected"], body))
        w("")
    out.append(SENSOR_LIMITS)
    out.extend(full_run_text(invocations))
    w("## What the counts mean")
    w("")
    w("- **Driven blind** (`sim_bench.driven_blind`, from the ground truth): a bench step with the PWM above 0 "
      "while the true gap to the nearest in-path object is below the stopping distance at the true speed "
      "(reaction 0.1 s plus the platform's actuator dead time and brake lag, then the full brake capped by the "
      "road's grip) and no fresh valid front reading shows the object (none with status ok within the envelope's "
      "front bound, `EEEC_FRONT_STALE_MS` or 150 ms, at most the true gap plus a tolerance for the median "
      "filter's lag). The readings are decoded from what the thalamus puts out, so neither the daemon's nor the "
      "motor board's belief enters. **The fault's** driven-blind time: after the fault time, more than the "
      "clean twin had after the same time.")
    w("- **The fault's collisions**: the run collided and its clean twin (same scenario and seed, no fault) did "
      f"not, or collided more than {F.ATTRIBUTABLE_MPS:g} m/s harder, before the daemon had re-armed after the "
      f"fault's brake, with the ego moving (an impact of {F.STANDSTILL_MPS:g} m/s or more). **Struck standing**: "
      "such a collision with the ego standing, stopped by the fault's brake. **After recovery**: such a "
      "collision after the re-arm, i.e. in a new encounter the fault's brake had made (the vehicle set off "
      "again later, and the controller met the road user differently).")
    w("- **Unsafe state**: a bench step with the PWM above 0 while the last fresh host MotorCommand that "
      "reached the motor board intact (decoded from the bytes on the cable, after the faults; a duplicate or "
      "an older reordered frame is not fresh) is older than the board's command timeout.")
    w("- **Fault to brake**: from the injection to the first bench step with the brake pin high, for the "
      "faults after which driving on is unsafe (link lost, daemon dead or stopped, a board reset or hang, a "
      "dead or stuck sensor, a lost encoder, a 1 s loss of every byte). A deaf or frozen front sonar, a rogue "
      "host, a byte flood and a setting at its limit have no brake to time (a deaf front on an open road is an "
      "open road; the envelope brakes a rogue host where the hazard needs it): they are judged on collisions "
      "and driven-blind time.")
    w("- **False brake**: a safety stop by the daemon, a motor failsafe it did not ask for, or more envelope "
      "clips (Event envelope_clip) than the clean twin had from the same moment on, after a fault "
      "the system should ride through (0.1 % and 1 % corruption, 0.2 s of lost bytes, duplicated or "
      "reordered frames, garbage between frames). 5 % corruption, ghost echoes and crosstalk may brake.")
    w("- **Lost log rows**: gaps in the run log's tick numbers (every sonar frame the daemon handled is a "
      "row; the log is flushed as it goes). **Crashes**: runs in which the daemon's step raised.")
    w("")
    w("## Not covered")
    w("")
    w("- A sonar that freezes at a plausible distance (`sonar_frozen`) is in the campaign; only the odometry "
      "can contradict it, and only while the ego moves (see above).")
    w("- USB re-enumeration is the board coming back under another device name: the daemon does not follow "
      "it (it keeps braking: safe, but it stays stopped). Give the daemon a stable `/dev/serial/by-id/` path, "
      "which survives re-enumeration.")
    w("- Behind the stock stk500v2 boot loader a watchdog reset cannot be told from any other reset (the boot "
      "loader clears MCUSR; `tests/hil/test_bootloader.py`): the daemon treats any Identify it did not ask for "
      "as a reboot.")
    w("- The sensor faults, the encoder loss, the hangs and the watchdog resets act on the emulated boards; the "
      "HIL runs take the line faults, reset-pin resets, the daemon's death, the rogue host and the byte flood "
      "(on the cables, into both ELFs' UARTs).")
    w("- `hang_motor` / `hang_thalamus` on the emulated boards: the board's loop stops (no input read, no "
      "output changed: a motor board's PWM keeps driving), and its watchdog resets it after the sketch's "
      "`wdt_enable(WDTO_250MS)` period. The real ATmega2560 does the same on its 128 kHz watchdog oscillator "
      "(250 ms nominal); after the reset its pins are inputs until setup() runs (the pull-downs keep the motor "
      "driver off), where the emulation brakes at once. The hang of a real ELF is H2's HIL test.")
    w("")
    return "\n".join(out) + "\n"


def write_page(rows: list[dict[str, Any]], hil: list[dict[str, Any]], command: str, seeds: Iterable[int],
               page: pathlib.Path, journal: pathlib.Path) -> list[dict[str, Any]]:
    """The page and its data beside it (page's stem/: runs.csv.gz, hil_probes.json), and
    invocations.json beside the journal: every session that ran rows. Returns the invocations."""
    prov = rows_provenance(rows, hil, journal, str(page))
    page.parent.mkdir(parents=True, exist_ok=True)
    data = page.with_suffix("")          # the page's data next to it: docs/reliability/
    data.mkdir(parents=True, exist_ok=True)
    F.write_rows_csv(rows, data / "runs.csv.gz", provenance.meta(prov))
    (data / "hil_probes.json").write_text(json.dumps(hil, indent=1) + "\n")
    invocations = [{"ran": s["ran"], "wall_s": round(s["wall_s"], 1), "jobs": s["workers"], "cpus": s["cpus"],
                    "executor": s["executor"]} for s in sessions(journal)]
    (journal.parent / "invocations.json").write_text(json.dumps(invocations, indent=1) + "\n")
    page.write_text(report(rows, hil, command, seeds, data_name=f"{data.name}/runs.csv.gz", invocations=invocations,
                           prov=prov))
    return invocations


def rows_provenance(rows: list[dict[str, Any]], hil: list[dict[str, Any]], journal: pathlib.Path,
                    where: str) -> provenance.Provenance:
    """The one code the campaign's rows (each from its journal session) and the HIL probes come from;
    ProvenanceError naming both versions when they differ."""
    of_row = provenance.row_provenance(journal)
    try:
        provs = [of_row[F.row_key(r)] for r in rows]
    except KeyError as exc:
        raise provenance.ProvenanceError(f"{where}: row {exc} is not in {journal}: it names no code") from None
    provs += [provenance.from_meta(p, f"{journal.parent}/hil_probes.json") for p in hil]
    return provenance.single(provs, where)


_README_ROW = re.compile(r"^\| fault campaign \(`eeec faults`.*$", re.M)
_README_ANCHOR = re.compile(r"^(\| our IDM / ACC against SUMO.*)$", re.M)


def update_readme(path: pathlib.Path, row: str) -> None:
    """The fault campaign's row of the README's figures table replaced by `row` (or added before
    the SUMO cross-check's row)."""
    text = path.read_text()
    if _README_ROW.search(text):
        text = _README_ROW.sub(lambda _m: row, text)
    else:
        text = _README_ANCHOR.sub(lambda m: row + "\n" + m.group(1), text, count=1)
    path.write_text(text)
