"""Per-run metrics of the controller comparison, from the ground truth only.

Nothing here reads what a controller believes: gaps, TTCs and speeds are the World's.
Definitions (docs/comparison.md repeats them):

  collision, impact_speed_mps   the World's first contact and the closing speed then
  min_gap_m, min_ttc_s          over the run (TTC = gap / closing speed, only while closing)
  first_brake_t_s, _ttc_s       the first time the brake came on while moving (> 0.1 m/s), and
                                the true TTC then
  ttc_under_1_5_s               time with TTC < 1.5 s
  mean_headway_s                time-weighted mean of gap / own speed while moving (> 0.1 m/s)
                                with an object ahead
  mean_speed_mps, distance_m    throughput: a controller that just stops scores low here
  max_decel_mps2, rms_jerk_mps3, hard_brakes, comfort_violation_s
                                up to the first contact only (after it the World holds the ego
                                behind the object: the crash, not a chosen deceleration)
  max_decel_mps2                the largest deceleration over any 50 ms
  rms_jerk_mps3                 RMS of the jerk of the 10 Hz acceleration (0.1 s differences)
  hard_brakes                   episodes of deceleration above 4 m/s^2 (10 Hz acceleration)
  comfort_violation_s           time above ISO 15622's limits for an ACC's automatic braking:
                                the 2 s mean deceleration above D_max(v) or the 1 s mean jerk
                                above J_max(v), with D_max 5 -> 3.5 m/s^2 and J_max 5 -> 2.5 m/s^3
                                falling linearly from 5 to 20 m/s (ISO 15622:2018), at the
                                full-scale speed v / K (sim_bench.ncap.K). The limit is for
                                comfort braking: an emergency brake breaks it by design.
  approach_speed_mps            the highest ego speed up to the first contact (the test speed
                                of the Euro NCAP score: our ego drives itself, nobody holds it
                                at a test speed until it brakes)
  max_jerk_mps3                 the largest |jerk| of the 10 Hz acceleration, up to the first contact
  emergency_stops               hard-brake episodes (as hard_brakes) that end at a standstill
                                (< 0.1 m/s) before the ego next accelerates (> 0.5 m/s^2)

From the rows (issue 22: severity and comfort beside the collision counts), each a function
of rows only:

  ncap_score(row)               Euro NCAP-style score of one run by speed reduction, after the
                                AEB rule of the Euro NCAP Assessment Protocol - Safety Assist,
                                version 9.0.1 (February 2019), section 5.3, as we read it: the
                                full point when the collision is avoided, else the relative
                                speed reduction (v_test - v_impact) / v_test, here with v_test the
                                approach speed. The protocol's own text could not be consulted
                                offline beyond its contents (colour bands and per-speed weights
                                are not applied): "NCAP-style", not an NCAP rating.
  pedestrian_fatality_risk(v)   the logistic risk of death of an adult pedestrian hit by the
                                front of a passenger car, Rosen & Sander (2009), "Pedestrian
                                fatality risk as a function of car impact speed", Accident
                                Analysis & Prevention 41(3) 536-542: 1 / (1 + exp(6.9 -
                                0.090 v)), v in km/h; the impact speed is scaled by the
                                platform's rule to full scale first (v_full = v / K, sim_bench.ncap).
                                Coefficients as we recall them; they reproduce the ratios the
                                abstract states (risk at 50 km/h > 2x at 40, > 5x at 30).
                                Vehicle impacts get no risk weight (an occupant curve needs the
                                delta-v and masses the bench does not model): their impact
                                speeds are shown instead.
  nuisance_runs(rows)           runs with a hard brake on a scenario, sonar and seed where the
                                physical oracle never braked (it knows every path: nothing
                                needed braking there)
  per_full_scale_km(k, d)       a count per km of full-scale distance (d / K)
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from sim_bench.ncap import K
from sim_bench.summary import TruthSample, decelerations

TTC_CRITICAL_S = 1.5
HARD_BRAKE_MPS2 = 4.0
MOVING_MPS = 0.1
# ISO 15622:2018 limits for automatic deceleration and its rate, full-scale speeds (m/s)
ISO_V_LO, ISO_V_HI = 5.0, 20.0
ISO_DECEL = (5.0, 3.5)
ISO_JERK = (5.0, 2.5)

METRIC_FIELDS = ["collision", "impact_speed_mps", "impact_object", "min_gap_m", "final_gap_m", "min_ttc_s", "ttc_under_1_5_s",
                 "first_brake_t_s", "first_brake_ttc_s",
                 "mean_headway_s", "mean_speed_mps", "distance_m", "duration_s", "max_decel_mps2",
                 "rms_jerk_mps3", "hard_brakes", "comfort_violation_s", "approach_speed_mps", "max_jerk_mps3",
                 "emergency_stops"]
ACCEL_AGAIN_MPS2 = 0.5      # an emergency stop ends once the ego accelerates again


def _limit(v_full: np.ndarray, lo_hi: tuple[float, float]) -> np.ndarray:
    f = np.clip((v_full - ISO_V_LO) / (ISO_V_HI - ISO_V_LO), 0.0, 1.0)
    return lo_hi[0] + (lo_hi[1] - lo_hi[0]) * f


def _resample(t: np.ndarray, y: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    grid = np.arange(t[0], t[-1] + 1e-9, step)
    return grid, np.interp(grid, t, y)


def run_metrics(truth: Sequence[TruthSample], summary: dict[str, Any]) -> dict[str, Any]:
    """The comparison's metrics of one run: its truth samples and its bench summary."""
    out: dict[str, Any] = {k: None for k in METRIC_FIELDS}
    out.update(collision=int(bool(summary.get("collision"))), impact_speed_mps=summary.get("impact_speed_mps"),
               impact_object=summary.get("impact_object"),
               min_gap_m=summary.get("min_gap_m"), final_gap_m=summary.get("final_gap_m"),
               min_ttc_s=summary.get("min_ttc_s"))
    if len(truth) < 2:
        return out
    n = len(truth)
    t = np.fromiter((s.t_s for s in truth), float, n)
    v = np.fromiter((s.ego_speed_mps for s in truth), float, n)
    x = np.fromiter((s.ego_x_m for s in truth), float, n)
    gap = np.array([np.nan if s.gap_m is None else s.gap_m for s in truth], float)
    ttc = np.array([np.nan if s.ttc_s is None else s.ttc_s for s in truth], float)
    dt = np.diff(t, append=t[-1])
    duration = float(t[-1] - t[0])
    out["duration_s"] = round(duration, 3)
    out["distance_m"] = round(float(x[-1] - x[0]), 4)
    out["mean_speed_mps"] = round(float(x[-1] - x[0]) / duration, 4) if duration > 0 else 0.0
    out["ttc_under_1_5_s"] = round(float(dt[np.nan_to_num(ttc, nan=np.inf) < TTC_CRITICAL_S].sum()), 3)
    follow = (v > MOVING_MPS) & ~np.isnan(gap)
    if follow.any():
        hw = np.where(follow, gap / np.maximum(v, MOVING_MPS), 0.0)
        out["mean_headway_s"] = round(float((hw * dt)[follow].sum() / dt[follow].sum()), 4) \
            if dt[follow].sum() > 0 else None
    # the first brake of a moving vehicle (the brake output on, after the start): when, and at
    # what true TTC (a brake held at standstill is not a decision to stop)
    brake = np.fromiter((s.brake > 0.0 for s in truth), bool, n)
    late = brake & (t > t[0] + 0.05) & (v > MOVING_MPS)
    if late.any():
        i = int(np.argmax(late))
        out["first_brake_t_s"] = round(float(t[i]), 3)
        out["first_brake_ttc_s"] = None if math.isnan(ttc[i]) else round(float(ttc[i]), 3)
    # the driving metrics end at the first contact: from then on the World holds the ego behind
    # the object, and that stop is the crash, not a deceleration the controller chose
    hit = next((i for i, s in enumerate(truth) if s.collided), None)
    end = n if hit is None else max(hit, 2)
    ta, va = t[:end], v[:end]
    out["max_decel_mps2"] = round(max(decelerations(truth[:end]), default=0.0), 4)
    out["approach_speed_mps"] = round(float(va.max()), 4)
    # 10 Hz acceleration and jerk
    g, vs = _resample(ta, va, 0.1)
    if len(g) >= 3:
        a = np.diff(vs) / 0.1
        jerk = np.diff(a) / 0.1
        out["rms_jerk_mps3"] = round(float(math.sqrt(np.mean(jerk ** 2))), 4)
        out["max_jerk_mps3"] = round(float(np.max(np.abs(jerk))), 4)
        hard = a < -HARD_BRAKE_MPS2
        out["hard_brakes"] = int(np.count_nonzero(hard[1:] & ~hard[:-1]) + (1 if hard[0] else 0))
        out["emergency_stops"] = emergency_stops(a, vs[1:])
        # ISO 15622: 2 s mean deceleration, 1 s mean jerk, against the speed-dependent limits
        v_full = vs / K
        viol = np.zeros(len(g), bool)
        if len(g) > 20:
            dec2 = np.full(len(g), 0.0)
            dec2[20:] = (vs[:-20] - vs[20:]) / 2.0
            viol |= dec2 > _limit(v_full, ISO_DECEL)
        acc = np.concatenate([[0.0], a])
        if len(g) > 10:
            jerk1 = np.zeros(len(g))
            jerk1[10:] = np.abs(acc[10:] - acc[:-10]) / 1.0
            viol |= (jerk1 > _limit(v_full, ISO_JERK)) & (acc < 0.0)
        out["comfort_violation_s"] = round(float(np.count_nonzero(viol) * 0.1), 2)
    else:
        out.update(rms_jerk_mps3=0.0, max_jerk_mps3=0.0, hard_brakes=0, comfort_violation_s=0.0, emergency_stops=0)
    return out


def emergency_stops(accel: np.ndarray, speed: np.ndarray) -> int:
    """Hard-brake episodes (accel < -HARD_BRAKE_MPS2) after which the speed falls below MOVING_MPS
    before the acceleration next exceeds ACCEL_AGAIN_MPS2; accel[i] is the rate into speed[i]."""
    stops, armed = 0, False
    for a, v in zip(accel, speed):
        if a < -HARD_BRAKE_MPS2:
            armed = True
        elif a > ACCEL_AGAIN_MPS2:
            armed = False
        if armed and v < MOVING_MPS:
            stops += 1
            armed = False
    return stops


# ------------------------------------------------------------------ from the rows

ROSEN_SANDER_2009 = (6.9, 0.090)   # logistic intercept and slope per km/h (see the module's text)


def _num(v: Any) -> float | None:
    if v is None or v == "":
        return None
    f = float(v)
    return None if math.isnan(f) else f


def ncap_score(row: dict[str, Any]) -> float | None:
    """1 for a run without a collision, else the relative speed reduction (v_test - v_impact) /
    v_test, v_test the approach speed; None for an error row or a collision without speeds."""
    if row.get("status", "ok") != "ok":
        return None
    if not int(row.get("collision") or 0):
        return 1.0
    v_test, v_imp = _num(row.get("approach_speed_mps")), _num(row.get("impact_speed_mps"))
    if v_test is None or v_imp is None or v_test <= 0.0:
        return None
    return min(1.0, max(0.0, (v_test - v_imp) / v_test))


def full_scale_kmh(v_platform_mps: float) -> float:
    """The platform's speed at full scale (speeds x K on the platform), in km/h."""
    return v_platform_mps / K * 3.6


def pedestrian_fatality_risk(v_platform_mps: float) -> float:
    """Rosen & Sander (2009)'s risk of death at this impact speed, scaled to full scale."""
    b0, b1 = ROSEN_SANDER_2009
    return 1.0 / (1.0 + math.exp(b0 - b1 * full_scale_kmh(max(v_platform_mps, 0.0))))


def fatality_risk(row: dict[str, Any]) -> float | None:
    """The risk weight of one run: 0 without a collision, the pedestrian curve at its impact
    speed for a pedestrian hit, None for a vehicle hit or an error (no curve applies)."""
    if row.get("status", "ok") != "ok":
        return None
    if not int(row.get("collision") or 0):
        return 0.0
    v = _num(row.get("impact_speed_mps"))
    if v is None or row.get("impact_object") != "pedestrian":
        return None
    return pedestrian_fatality_risk(v)


def nuisance_runs(rows: Sequence[dict[str, Any]], oracle: str = "oracle-physical",
                  reference: Sequence[dict[str, Any]] | None = None) -> dict[tuple[str, str, str], tuple[int, int]]:
    """(scenario, sonar, controller) -> (runs with a hard brake where the physical oracle never
    braked on the same scenario, sonar and seed, runs with such an oracle twin). `reference`: the
    rows the oracle's runs are taken from (default `rows`; the envelope's page section takes the
    oracle's runs with the envelope off, which no envelope brake moved)."""
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    ref = ok if reference is None else [r for r in reference if r.get("status", "ok") == "ok"]
    quiet = {(str(r["scenario"]), str(r["sonar"]), int(float(r["seed"]))) for r in ref
             if str(r["controller"]) == oracle and r.get("first_brake_t_s") in (None, "")}
    out: dict[tuple[str, str, str], tuple[int, int]] = {}
    for r in ok:
        key = (str(r["scenario"]), str(r["sonar"]), int(float(r["seed"])))
        if key not in quiet:
            continue
        cell = (str(r["scenario"]), str(r["sonar"]), str(r["controller"]))
        k, n = out.get(cell, (0, 0))
        out[cell] = (k + int(float(r.get("hard_brakes") or 0) > 0), n + 1)
    return out


def per_full_scale_km(count: float, distance_m: float) -> float | None:
    """`count` per km of full-scale distance (the platform's metres / K)."""
    km = distance_m / K / 1000.0
    return None if km <= 0.0 else count / km


__all__ = ["METRIC_FIELDS", "run_metrics", "TTC_CRITICAL_S", "HARD_BRAKE_MPS2", "emergency_stops", "ncap_score",
           "pedestrian_fatality_risk", "fatality_risk", "full_scale_kmh", "nuisance_runs", "per_full_scale_km"]
