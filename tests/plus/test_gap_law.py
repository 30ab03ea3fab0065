"""eeec-plus's gap law on hand-built percepts: it follows at fear's headway, brakes at the guard's
stopping distance (and holds it), and brakes for a walker the corner sonars predict in the lane,
not for one who will have cleared it, releasing once the walker is clear."""
import math

import pytest

from eeec.baselines.actuator import load_actuator
from eeec.controller import Percept
from eeec.plus import EEECPlus, load_plus_params
from eeec.plus import gap_law

P = load_plus_params()
BRAKE = load_actuator().brake_full_mps2


def _ctl(**over):
    return EEECPlus(load_plus_params(over) if over else P)


def test_fear_sets_the_headway_between_calm_and_afraid():
    ts = [float(gap_law.headway(gap_law.fear_fraction(lv, False, P), P)) for lv in range(5)]
    assert ts[0] == P.headway_calm_s and ts[-1] == P.headway_fear_s
    assert all(a < b for a, b in zip(ts, ts[1:]))          # more fear, a longer gap
    # rule iv (an aggressive leader learned) keeps at least the Medium headway
    assert float(gap_law.fear_fraction(0, True, P)) == P.aggressive_min_level / 4


def test_follows_a_leader_at_its_speed_at_fears_desired_gap():
    c = _ctl()
    v = 2.0
    # at the desired gap s0 + v T(level), behind a leader at the same speed: the gap term cancels
    # what the free-road term asks, within the IDM's equilibrium (a = a [1 - (v/v0)^4 - 1] < 0 small)
    d = c.step(Percept(front_m=4.0, ego_speed_mps=v, closing_speed_mps=0.0), 0.0)
    t_h = d.details["time_headway_s"]
    assert d.details["desired_gap_m"] == pytest.approx(P.min_gap_m + v * t_h)
    s_eq = (P.min_gap_m + v * t_h) / math.sqrt(1.0 - (v / P.desired_speed_mps) ** P.delta)
    c2 = _ctl()
    d = c2.step(Percept(front_m=s_eq, ego_speed_mps=v, closing_speed_mps=0.0), 0.0)
    if d.details["time_headway_s"] == t_h:                  # the same fear level at that gap
        assert d.command.accel_mps2 == pytest.approx(0.0, abs=1e-9)
    assert not d.command.emergency and d.details["ctrl_state"] == "follow"
    # far behind: it closes up; too close: it drops back, short of the guard
    assert _ctl().step(Percept(8.0, v, 0.0), 0.0).command.accel_mps2 > 0.0
    near = _ctl().step(Percept(2.0, v, 0.0), 0.0)
    assert near.command.accel_mps2 < 0.0 and not near.command.emergency


def test_the_guard_brakes_at_reaction_plus_braking_distance_plus_margin():
    v = 2.5
    d_g = float(gap_law.guard_distance(v, 0.0, BRAKE, P))
    assert d_g == pytest.approx(P.guard_margin_m + v * P.reaction_time_s
                                + v * v / (2 * P.guard_brake_fraction * BRAKE))
    outside = _ctl().step(Percept(d_g + 1e-6, v, v), 0.0)             # a stopped object just beyond it
    assert not outside.command.emergency and outside.details["ctrl_state"] != "guard"
    at = _ctl().step(Percept(d_g, v, v), 0.0)                         # ... at it: the platform's brake
    assert at.command.emergency and at.command.brake == 1.0 and at.details["ctrl_state"] == "guard"
    assert at.command.accel_mps2 == -BRAKE
    # not closing (a leader at our speed at that gap): no guard, the gap law drops back
    assert not _ctl().step(Percept(d_g, v, 0.0), 0.0).command.emergency
    # closing unknown (NaN): it may be standing, the guard brakes
    assert _ctl().step(Percept(d_g, v, float("nan")), 0.0).command.emergency


def test_the_guard_counts_on_the_leaders_own_stop():
    v, v_lead = 2.5, 2.0
    d_g = float(gap_law.guard_distance(v, v_lead, BRAKE, P))
    assert d_g < float(gap_law.guard_distance(v, 0.0, BRAKE, P))
    assert _ctl().step(Percept(d_g, v, v - v_lead), 0.0).command.emergency
    assert not _ctl().step(Percept(d_g + 0.01, v, v - v_lead), 0.0).command.emergency


def test_the_guard_holds_until_stopped_even_if_the_echo_is_lost():
    c = _ctl()
    v = 2.5
    d_g = float(gap_law.guard_distance(v, 0.0, BRAKE, P))
    assert c.step(Percept(d_g - 0.1, v, v), 0.0).command.emergency
    # fear falls and the echo goes (None): unknown is not clear, the brake stays on
    assert c.step(Percept(None, 1.5, 0.0), 0.1).command.emergency
    d_slow = float(gap_law.guard_distance(1.0, 0.0, BRAKE, P))
    assert c.step(Percept(d_slow + 0.1, 1.0, 1.0), 0.2).command.emergency   # inside d_g + release: held
    # stopped: the guard lets go (the gap law holds a stopped car near an object with s0)
    d = c.step(Percept(0.5, 0.0, 0.0), 0.3)
    assert not d.command.emergency and d.details["ctrl_state"] != "guard"


def test_the_guard_releases_when_the_object_pulls_away():
    c = _ctl()
    v = 2.0
    d_g = float(gap_law.guard_distance(v, 0.0, BRAKE, P))
    assert c.step(Percept(d_g - 0.1, v, v), 0.0).command.emergency
    assert c.step(Percept(d_g, 1.8, -(P.opening_release_mps + 0.05)), 0.1).command.emergency is False


# --- the crossing case: the right corner sonar (heading h, beam +-alpha) sees a walker

H = math.radians(P.side_heading_deg)


def _walk(c, v, r0, u, steps=6, dt=0.099, t0=0.0, front=None):
    """Feed the right sonar a walker at range r0 moving toward the path at u (m/s), on the axis."""
    d = None
    for k in range(steps):
        t = t0 + k * dt
        r = r0 - (v * math.cos(H) + u * math.sin(H)) * (k * dt)
        d = c.step(Percept(front, v, 0.0, right_m=r, right_fresh=True, left_m=None, left_fresh=True), t)
    return d


def test_a_walker_entering_the_path_is_braked_for_from_the_side_sonar():
    c = _ctl()
    d = _walk(c, 1.0, 2.0, 0.5)
    assert d.details["intrusion_m"] is not None and d.details["intrusion_m"] < 2.0
    assert d.details["gap_m"] == d.details["intrusion_m"]       # the walker is the nearest object in the path
    assert d.command.accel_mps2 < -0.5                           # braking before the front sonar sees it
    # the same range history from a still object (closing at the ego's own motion): nothing
    still = _walk(_ctl(), 1.0, 2.0, 0.0)
    assert still.details["intrusion_m"] is None and still.command.accel_mps2 > 0.0


def test_a_walker_who_will_have_cleared_the_lane_is_not_braked_for():
    # a slow ego, a runner near the lane: out of it (with the slack) before the ego can get there,
    # even accelerating
    d = _walk(_ctl(conflict_slack_s=0.2), 0.3, 1.2, 4.0, steps=3)
    assert d.details["intrusion_m"] is None and d.command.accel_mps2 > 0.0
    # the same runner in front of a faster ego is in its way
    d = _walk(_ctl(conflict_slack_s=0.2), 1.5, 1.2, 4.0, steps=3)
    assert d.details["intrusion_m"] is not None


def test_a_slowed_ego_keeps_the_walker_until_it_could_not_reach_it_even_accelerating():
    # nearly stopped behind a slow walker: at its own speed it would arrive late, but it may accelerate
    c = _ctl()
    d = _walk(c, 0.15, 1.5, 0.3, steps=4)
    free = _ctl().step(Percept(None, 0.15, 0.0), 0.0).command.accel_mps2
    assert d.details["intrusion_m"] is not None and d.details["gap_m"] == d.details["intrusion_m"]
    assert d.command.accel_mps2 < free - 0.2      # it creeps up to s0 short of the walker, no more


def test_braking_for_the_walker_ends_when_it_has_cleared():
    c = _ctl()
    v = 1.0
    assert _walk(c, v, 2.0, 0.5).details["intrusion_m"] is not None
    # the walker leaves the side beam (no echo); the conflict is held side_hold_s, then released
    t = 6 * 0.099
    d = c.step(Percept(None, v, 0.0, right_m=None, right_fresh=True), t)
    assert d.details["intrusion_m"] is not None                  # held: it is entering the front beam
    d = c.step(Percept(None, v, 0.0, right_m=None, right_fresh=True), t + P.side_hold_s + 0.05)
    assert d.details["intrusion_m"] is None and d.command.accel_mps2 > 0.0


def test_an_unknown_own_speed_plans_with_the_cruise_speed():
    d = _ctl().step(Percept(1.0, float("nan"), float("nan")), 0.0)
    assert d.command.emergency            # 1 m is inside the cruise speed's stopping distance


def test_a_walker_who_stops_beside_the_lane_stays_an_object_while_the_side_sees_it():
    # detected walking in, then standing: its range now closes only at the ego's own motion
    c = _ctl()
    v = 0.4
    _walk(c, v, 1.5, 0.5, steps=4)
    t, r = 4 * 0.099, 1.5 - (v * math.cos(H) + 0.5 * math.sin(H)) * 4 * 0.099
    for k in range(1, 15):                         # 1.4 s standing, longer than side_hold_s
        d = c.step(Percept(None, v, 0.0, right_m=r - v * math.cos(H) * k * 0.099, right_fresh=True), t + k * 0.099)
        assert d.details["intrusion_m"] is not None, k
    assert 14 * 0.099 > P.side_hold_s
