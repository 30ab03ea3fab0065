"""`eeec experiment sensitivity`: how the headline results move with the choices the paper leaves open.

Each variant changes one choice of the shipped amygdala config (or the hardware), everything else
stays; the Type 3 studies (3A, 3B, 3C, the paper's repetitions) run again for it in virtual time on
the same seeds. The headline metrics of each variant are set against the baseline's, one tornado
plot per metric. The choices:

  rule rates        the shipped 1.5 / 0.9 m/s^2 against the paper's printed 0.05 / 0.03
  appraisal brake   the deceleration the SSD assumes, 3 (shipped) against the bench's 8 m/s^2
  fear threshold    halved and doubled
  level boundaries  all four shifted down and up by 0.05
  learner window    15 s against 10 and 20 s
  switch count      3 against 2 and 4
  sonar range       5 m against the paper's 10 m: the thalamus's range raised, its pings spaced
                    60 ms so a 10 m echo fits, and a high-range sensor on the bench (a ping that
                    hears nothing does not end in an HC-SR04's 38 ms pulse)
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from importlib import resources
from typing import Any

import numpy as np

from eeec import tomlfile
from eeec.amygdala.config import load_config
from eeec.baselines.actuator import load_actuator
from eeec.protocol import CONFIG_KEYS, ConfigKey
from sim_bench.boards import ThalamusBoard

from . import plots
from .common import Context, Outcome
from .report import command_section, image, link, num, table
from .scenarios import dumps
from .tidy import write_csv
from .type3 import STUDIES as T3, run_study

NAME = "sensitivity"
TITLE = "Sensitivity: the headline results against the choices the paper leaves open"
STUDIES = ("type3a", "type3b", "type3c")
PAPER_SONAR_M = 10.0


def _shipped() -> dict[str, Any]:
    return tomlfile.read_toml(resources.files("eeec.amygdala").joinpath("default_config.toml"), "default_config.toml")


def variants() -> list[tuple[str, str, str, dict[str, Any]]]:
    """(parameter, side, label, config overrides): side is "low" or "high" against the shipped value.
    The key "boards" holds thalamus settings for the daemon config instead of the agent's."""
    cfg = load_config()
    literal = tomlfile.read_toml(resources.files("eeec.amygdala").joinpath("paper-literal-rates.toml"),
                                 "paper-literal-rates.toml")
    b = list(cfg.levels.boundaries)
    th = cfg.fear.threshold
    ln = cfg.learning
    brake = load_actuator().brake_full_mps2
    return [
        ("rule rates", "low", f"paper's printed {literal['rules']['accel_high_mps2']:g} / "
                              f"{literal['rules']['accel_low_mps2']:g}", {"rules": literal["rules"]}),
        ("appraisal brake", "high", f"{brake:g} m/s^2 (the bench's brake)", {"appraisal": {"decel_mps2": brake}}),
        ("fear threshold", "low", f"{th / 2:g}", {"fear": {"threshold": th / 2}}),
        ("fear threshold", "high", f"{th * 2:g}", {"fear": {"threshold": th * 2}}),
        ("level boundaries", "low", "all - 0.05", {"levels": {"boundaries": [round(x - 0.05, 4) for x in b]}}),
        ("level boundaries", "high", "all + 0.05", {"levels": {"boundaries": [round(x + 0.05, 4) for x in b]}}),
        ("learner window", "low", f"{ln.window_s * 2 / 3:g} s", {"learning": {"window_s": ln.window_s * 2 / 3}}),
        ("learner window", "high", f"{ln.window_s * 4 / 3:g} s", {"learning": {"window_s": ln.window_s * 4 / 3}}),
        ("switch count", "low", f"{ln.switch_threshold - 1}", {"learning": {"switch_threshold": ln.switch_threshold - 1}}),
        ("switch count", "high", f"{ln.switch_threshold + 1}", {"learning": {"switch_threshold": ln.switch_threshold + 1}}),
    ] + _sonar_variant()


def _sonar_variant() -> list[tuple[str, str, str, dict[str, Any]]]:
    """The paper's 10 m sonar: the thalamus's range raised, and its pings spaced so that the round
    trip of a 10 m echo fits between two (each sensor is then read less often)."""
    possible, _ = sonar_variant_possible()
    if not possible:
        return []
    mm = int(PAPER_SONAR_M * 1000)
    round_trip_ms = 2.0 * PAPER_SONAR_M / 343.0 * 1000.0
    interval = max(CONFIG_KEYS[ConfigKey.SONAR_INTERVAL_MS].default, int(math.ceil(round_trip_ms / 10.0)) * 10)
    # a high-range sensor: a ping that heard nothing ends after the farthest echo's round trip, not
    # with the HC-SR04's 38 ms pulse (which a 10 m range would read as an echo at 6.5 m)
    pulse_ms = round(round_trip_ms + 0.5, 1)
    return [("sonar range", "high", f"{PAPER_SONAR_M:g} m, pings {interval} ms apart",
             {"boards": {"thalamus": {"sonar_max_range_mm": mm, "sonar_interval_ms": interval}},
              "scenario": {"sonar": {"no_target_pulse_ms": pulse_ms}}})]


def sonar_variant_possible() -> tuple[bool, float]:
    key = CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM]
    return key.max >= PAPER_SONAR_M * 1000.0, key.max / 1000.0


# --------------------------------------------------------------------------- metrics

def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(xs)) if xs else None


METRICS = [   # (key, label, unit)
    ("first_echo", "3A: first echo of the hazard at (mean)", "m"),
    ("gap_medium", "3A: gap when fear first reaches Medium (mean)", "m"),
    ("gap_high", "3A: gap when fear first reaches High (mean)", "m"),
    ("collisions", "3A + 3B + 3C: collisions", "runs"),
    ("learned_aggressive", "3B: aggressive-leader runs with a learned period", "runs"),
    ("learned_calm", "3B: calm-leader runs with a learned period", "runs"),
    ("margin_3c", "3C: stopping margin (mean)", "m"),
    ("stop_3a", "3A: stopped short of the hazard at (mean)", "m"),
]


def metrics(summaries: dict[str, list[dict]]) -> dict[str, float | None]:
    a, b, c = summaries["type3a"], summaries["type3b"], summaries["type3c"]
    return {
        "first_echo": _mean([s.get("first_echo_gap_m") for s in a]),
        "gap_medium": _mean([s.get("gap_at_medium_m") for s in a]),
        "gap_high": _mean([s.get("gap_at_high_m") for s in a]),
        "collisions": float(sum(1 for s in a + b + c if s.get("collision"))),
        "learned_aggressive": float(sum(1 for s in b if s["arm"] == "aggressive" and s.get("learned_periods"))),
        "learned_calm": float(sum(1 for s in b if s["arm"] == "non-aggressive" and s.get("learned_periods"))),
        "margin_3c": _mean([s.get("stopping_margin_m") for s in c]),
        "stop_3a": _mean([s.get("stop_gap_m") for s in a]),
    }


# --------------------------------------------------------------------------- running

def _run_variant(ctx: Context, name: str, overrides: dict[str, Any]) -> dict[str, list[dict]]:
    vdir = ctx.out / "variants" / name
    vdir.mkdir(parents=True, exist_ok=True)
    controller, daemon = "eeec", None
    agent = {k: v for k, v in overrides.items() if k not in ("boards", "scenario")}
    if agent:
        path = vdir / "agent.toml"
        path.write_text(dumps(agent), encoding="utf-8")
        controller = f"eeec:{path}"
    if "boards" in overrides:
        path = vdir / "daemon.toml"
        path.write_text(dumps({"boards": overrides["boards"]}), encoding="utf-8")
        daemon = str(path)
    out: dict[str, list[dict]] = {}
    for study in STUDIES:
        sub = dataclasses.replace(ctx, out=vdir / study, controller=controller, daemon_config=daemon, wide_seeds=0,
                                  progress=False, scenario_overrides=overrides.get("scenario", {}))
        _, _, summaries = run_study(sub, T3[study])
        out[study] = summaries
    return out


def run(ctx: Context) -> Outcome:
    t0 = time.monotonic()
    ctx.out.mkdir(parents=True, exist_ok=True)
    base = metrics(_run_variant(ctx, "baseline", {}))
    rows: list[dict[str, Any]] = [dict(parameter="baseline", side="", label="shipped config", **base)]
    for i, (param, side, label, over) in enumerate(variants()):
        m = metrics(_run_variant(ctx, f"v{i:02d}", over))
        rows.append(dict(parameter=param, side=side, label=label, **m))
    possible, protocol_max_m = sonar_variant_possible()
    files = [write_csv(ctx.out / "sensitivity.csv", rows, ["parameter", "side", "label"] + [k for k, _, _ in METRICS])]
    for key, label, unit in METRICS:
        files.append(_tornado(rows, key, label, unit, ctx.out / f"tornado_{key}.png"))
    headline = {"baseline": base, "variants": rows[1:], "sonar_variant_run": possible}

    def render(prefix: str) -> str:
        parts = [command_section(ctx.command)]
        parts.append("Each variant changes one choice and reruns the Type 3 studies (3A, 3B, 3C at the paper's "
                     "repetitions, the same seeds, virtual time); everything else is the shipped config. "
                     f"Rows: {link(prefix, 'sensitivity.csv')}; each variant's agent config is in "
                     "`variants/*/agent.toml`, a board setting in `variants/*/daemon.toml`.\n")
        head = ["parameter", "variant"] + [f"{label} ({unit})" for _, label, unit in METRICS]
        body = [[r["parameter"], r["label"]] + [num(r[k], 2) for k, _, _ in METRICS] for r in rows]
        parts.append(table(head, body))
        # what moves: the largest change of each metric, from the rows
        parts.append("\nThe largest move of each metric against the baseline:\n")
        for key, label, unit in METRICS:
            if base[key] is None:
                continue
            moves = [(abs(r[key] - base[key]), r) for r in rows[1:] if r[key] is not None]
            if not moves:
                continue
            d, r = max(moves, key=lambda m: m[0])
            if d == 0:
                parts.append(f"- {label}: no variant moves it from {base[key]:.2f} {unit}.")
            else:
                parts.append(f"- {label}: {base[key]:.2f} -> {r[key]:.2f} {unit} with {r['parameter']} = "
                             f"{r['label']}.")
        if not possible:
            ghost_m = ThalamusBoard.NO_TARGET_PULSE_US * 1e-6 * 343.0 / 2.0
            parts.append(f"\nNot run: the sonar range of the paper ({PAPER_SONAR_M:g} m). The protocol caps "
                         f"`sonar_max_range_mm` at {protocol_max_m:g} m, and the firmware's echo timeout and ping "
                         "interval are sized for that range. The sonar the bench emulates (HC-SR04 class) ends a "
                         f"ping that heard nothing with a {ThalamusBoard.NO_TARGET_PULSE_US / 1000:g} ms pulse, "
                         f"which a {PAPER_SONAR_M:g} m range would read as an echo at {ghost_m:.1f} m: the paper's "
                         "\"high range\" sonars need their own sensor model, range limit and echo timeout.\n")
        for key, label, _ in METRICS:
            parts.append(image(prefix, f"tornado_{key}.png", label))
        return "\n".join(parts)

    highlights = []
    for key, label, unit in METRICS[1:4] + METRICS[6:7]:
        if base[key] is None:
            continue
        vals = [r[key] for r in rows[1:] if r[key] is not None]
        if vals:
            highlights.append((f"{label}: baseline and range over the variants ({unit})",
                               f"{base[key]:.2f}; {min(vals):.2f}-{max(vals):.2f}", "–"))
    return Outcome(NAME, TITLE, render, headline, files, time.monotonic() - t0, highlights)


def _tornado(rows: list[dict], key: str, label: str, unit: str, path: pathlib.Path) -> pathlib.Path:
    base = rows[0][key]
    params = list(dict.fromkeys(r["parameter"] for r in rows[1:]))
    fig, ax = plots.figure(size=(7.0, 0.45 * len(params) + 1.2))
    for i, p in enumerate(params):
        for r in rows[1:]:
            if r["parameter"] != p or r[key] is None or base is None:
                continue
            d = r[key] - base
            colour = "tab:blue" if r["side"] == "low" else "tab:red"
            ax.barh(i, d, color=colour, alpha=0.7, height=0.6)
            ax.text(d, i, f" {r['label']}", va="center", ha="left" if d >= 0 else "right", fontsize=6)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(range(len(params)))
    ax.set_yticklabels(params, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(f"change against the baseline ({'–' if base is None else f'{base:.2f}'} {unit})")
    ax.set_title(f"{label} (blue: the lower value, red: the higher)", fontsize=8)
    ax.margins(x=0.35)
    return plots.save(fig, path)
