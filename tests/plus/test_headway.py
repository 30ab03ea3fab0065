"""Fear's headway (gap_law.fear_headway): a rise in fear lengthens the gap law's headway at once for an
object closing faster than opening_release_mps, and on a steady gap only as far as the gap affords it,
so fear never brakes hard to open a steady gap (that braking, passed down a platoon, amplified it);
once taken up the headway is held while the gap shrinks, and it falls at once when fear falls."""
import math

import pytest

from eeec.baselines.actuator import load_actuator
from eeec.controller import Percept
from eeec.plus import EEECPlus, gap_law, load_plus_params

P = load_plus_params()
BRAKE = load_actuator().brake_full_mps2
CALM, FEAR = P.headway_calm_s, P.headway_fear_s
B = gap_law.comfort_decel(1.0, P)                # b at Very High fear


def _eq_gap(v, t_h, p=P):
    return (p.min_gap_m + v * t_h) / math.sqrt(1.0 - (v / p.desired_speed_mps) ** p.delta)


def _accel(v, gap, v_lead, t_h, p=P):
    return float(gap_law.gap_accel(v, gap, True, gap_law.desired_gap(v, v_lead, t_h, B, p), p))


def _follow(p, v_lead=1.5, seconds=20.0, dt=0.05):
    """Behind a leader at a steady speed, from the calm equilibrium gap, with fear at Very High all along:
    the headways held and the accelerations of the gap law, tick by tick."""
    v, t_h = v_lead, p.headway_calm_s
    s = _eq_gap(v, t_h, p)
    heads, accels = [], []
    for _ in range(int(seconds / dt)):
        t_h = float(gap_law.fear_headway(1.0, t_h, v, s, v_lead, True, B, p))
        a = min(p.max_accel_mps2, max(-BRAKE, _accel(v, s, v_lead, t_h, p)))
        heads.append(t_h)
        accels.append(a)
        v = max(0.0, v + a * dt)
        s += (v_lead - v) * dt
    return heads, accels, s


def test_a_rise_in_fear_never_brakes_harder_than_the_opening_decel():
    # steady behind a leader at the calm equilibrium gap; fear jumps to Very High
    v = 1.5
    s = _eq_gap(v, CALM)
    t_h = float(gap_law.fear_headway(1.0, CALM, v, s, v, True, B, P))
    assert CALM <= t_h < FEAR
    assert _accel(v, s, v, t_h) >= -P.headway_rise_decel_mps2 - 1e-9
    # fear's whole headway at once (the law before issue 23's platoon fix) brakes to open the gap
    assert _accel(v, s, v, FEAR) < -5 * max(P.headway_rise_decel_mps2, 0.05)


def test_behind_a_steady_leader_fear_takes_up_its_headway_gently():
    p = load_plus_params({"headway_rise_decel_mps2": 0.05})
    heads, accels, s = _follow(p)
    assert heads[-1] == pytest.approx(p.headway_fear_s)                  # fear's headway reached ...
    assert min(accels) >= -0.05 - 1e-6                                     # ... braking at most a_o
    assert s > _eq_gap(1.5, CALM, p) + 0.5 * 1.5 * (p.headway_fear_s - CALM)   # the gap has opened
    # with a_o = 0 a steady leader's gap never grows, and fear's headway stays where the gap is
    heads0, accels0, _ = _follow(load_plus_params({"headway_rise_decel_mps2": 0.0}))
    assert heads0[-1] == pytest.approx(CALM, abs=1e-6) and min(accels0) >= -1e-9


def test_where_the_gap_affords_it_fear_takes_up_its_headway_at_once():
    # far behind a leader a little slower (closing slower than opening_release_mps): the gap affords it
    v, v_lead = 1.5, 1.4
    assert v - v_lead < P.opening_release_mps
    t_h = float(gap_law.fear_headway(1.0, CALM, v, 8.0, v_lead, True, B, P))
    assert t_h == FEAR
    # standing, even inside s0: any headway (v T = 0)
    assert float(gap_law.fear_headway(1.0, CALM, 0.0, 0.3, 0.0, True, B, P)) == FEAR


def test_a_closing_object_gets_fears_headway_at_once():
    p = load_plus_params({"opening_release_mps": 0.25})
    v, s = 1.0, 1.2                        # a short gap that affords no more than T_calm
    assert float(gap_law.affordable_headway(v, s, v - 0.5, B, p)) < p.headway_calm_s
    # closing faster than opening_release_mps: fear brakes for it, its whole headway at once
    assert float(gap_law.fear_headway(1.0, CALM, v, s, v - 0.5, True, B, p)) == p.headway_fear_s
    # at the bound (noise, a steady gap): only what the gap affords
    assert float(gap_law.fear_headway(1.0, CALM, v, s, v - 0.25, True, B, p)) == p.headway_calm_s


def test_the_headway_taken_up_is_held_while_the_gap_shrinks():
    v = 2.0
    # fear's headway held; the gap shrinks slowly (below opening_release_mps) to one that affords far less
    v_lead = v - 0.5 * P.opening_release_mps
    assert float(gap_law.affordable_headway(v, 2.0, v_lead, B, P)) < CALM
    t_h = float(gap_law.fear_headway(1.0, FEAR, v, 2.0, v_lead, True, B, P))
    assert t_h == FEAR                     # the law keeps its gap feedback: it brakes for fear's gap
    # an echo lost (nothing ahead): held as well
    assert float(gap_law.fear_headway(1.0, FEAR, v, 0.0, v, False, B, P)) == FEAR
    assert float(gap_law.fear_headway(1.0, CALM, 0.0, 0.0, 0.0, False, B, P)) == CALM    # standing too


def test_the_headway_falls_at_once_when_fear_falls():
    assert float(gap_law.fear_headway(0.0, FEAR, 2.0, 9.0, 2.0, True, B, P)) == CALM
    half = float(gap_law.headway(0.5, P))
    assert float(gap_law.fear_headway(0.5, FEAR, 2.0, 9.0, 2.0, True, B, P)) == pytest.approx(half)


def test_closing_counts_against_the_headway_opening_does_not_count_for_it():
    v, s = 1.5, 3.0
    steady = float(gap_law.affordable_headway(v, s, v, B, P))
    assert float(gap_law.affordable_headway(v, s, v - 0.5, B, P)) < steady     # closing: less
    assert float(gap_law.affordable_headway(v, s, v + 0.5, B, P)) == steady    # opening: the steady one
    # a_o = 0: the steady headway is the one whose IDM equilibrium gap is the gap
    p0 = load_plus_params({"headway_rise_decel_mps2": 0.0})
    t0 = float(gap_law.affordable_headway(v, s, v, B, p0))
    assert _eq_gap(v, t0, p0) == pytest.approx(s)


def test_the_controller_logs_the_headway_it_holds():
    c = EEECPlus()
    v = 2.0
    d = c.step(Percept(front_m=_eq_gap(v, CALM), ego_speed_mps=v, closing_speed_mps=0.0), 0.0)
    assert d.details["time_headway_s"] == c.headway
    assert d.details["desired_gap_m"] == pytest.approx(P.min_gap_m + v * c.headway)
    c.headway = FEAR
    c.reset()
    assert c.headway == CALM
