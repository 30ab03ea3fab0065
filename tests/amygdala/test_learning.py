"""Rule iv: the traffic-pattern learner on scripted fear-level sequences (figures 15 and 16)."""
from __future__ import annotations

import pytest

from eeec.amygdala import Config, FearLevel, TrafficPatternLearner, select_rule

L = FearLevel
HZ = 30.0   # the paper's log "ms" read as control ticks at the platform's 30 Hz


def learner(**kw):
    c = Config().learning
    return TrafficPatternLearner(kw.get("window_s", c.window_s), kw.get("switch_threshold", c.switch_threshold),
                                 kw.get("hold_s", c.hold_s))


def run(levels):
    """Feed one level per tick; returns [(tick, level, state, rule)]."""
    lr = learner()
    out = []
    for tick, level in enumerate(levels):
        s = lr.update(level, tick / HZ)
        out.append((tick, level, s, select_rule(level, s.learned)))
    return out


def script(*spans):
    """spans of (until_tick_inclusive, level or callable(tick) -> level)."""
    levels, tick = [], 0
    for until, level in spans:
        while tick <= until:
            levels.append(level(tick) if callable(level) else level)
            tick += 1
    return levels


def alternate(period):
    return lambda tick: L.HIGH if (tick // period) % 2 == 0 else L.MEDIUM


def test_figure_15_aggressive_leader():
    levels = script(
        (140, L.LOW),               # rule i with low fear
        (203, L.MEDIUM),
        (230, L.VERY_HIGH),         # at 204: very high fear, brake
        (476, L.MEDIUM),
        (1490, alternate(20)),      # 477-1490: frequent High<->Medium switches
        (1690, L.LOW),              # low fear again, but rule ii is held
        (2040, L.MEDIUM),
        (2100, L.LOW),              # 2041: low fear, rule i again
    )
    trace = run(levels)
    by_tick = {t: (lv, s, rule) for t, lv, s, rule in trace}
    # the single brake at 204 (2 switches) teaches nothing
    assert not any(s.learned for t, _, s, _ in trace if t < 477)
    assert by_tick[100][2] == 1 and by_tick[210][2] == 3 and by_tick[300][2] == 2
    # learned aggressive within a couple of seconds of frequent switching
    learned_at = next(t for t, _, s, _ in trace if s.learned)
    assert 477 < learned_at < 477 + 3 * HZ
    # while learned, High still brakes and everything else is rule ii
    for t, lv, s, rule in trace:
        if learned_at <= t <= 1490:
            assert s.learned
            assert rule == (3 if lv >= L.HIGH else 2)
    # rule ii is held into the low-fear stretch after the switching stops ...
    assert by_tick[1500][1].learned and by_tick[1500][2] == 2
    # ... for hold_s, then released back to rule i while the fear stays low
    release = next(t for t, _, s, _ in trace if t > 1490 and not s.learned)
    last_switch = max(t for t, _, s, _ in trace if s.switched)
    assert release == pytest.approx(last_switch + Config().learning.hold_s * HZ, abs=1)
    assert release < 1690 and by_tick[1680][2] == 1
    assert by_tick[1800][2] == 2 and not by_tick[1800][1].learned  # medium fear: rule ii by level
    assert by_tick[2050][2] == 1


def test_figure_16_one_switch_then_a_burst():
    levels = script(
        (100, L.LOW),
        (200, L.MEDIUM),
        (215, L.HIGH),              # the single medium -> high excursion
        (341, lambda t: L.MEDIUM if t < 300 else L.LOW),
        (422, alternate(8)),        # 342-422: many switches over a short span
        (700, L.LOW),
    )
    trace = run(levels)
    assert not any(s.learned for t, _, s, _ in trace if t < 342)
    assert {rule for t, _, _, rule in trace if t <= 100} == {1}
    assert {rule for t, _, _, rule in trace if 100 < t <= 200} == {2}
    learned_at = next(t for t, _, s, _ in trace if s.learned)
    assert 342 < learned_at <= 422
    assert all(rule == 2 for t, lv, _, rule in trace if 423 <= t < 500)   # low fear, rule ii held
    assert trace[-1][3] == 1                                              # released again


def test_switches_are_counted_only_between_medium_and_high_side():
    lr = learner(switch_threshold=100)
    seq = [L.MEDIUM, L.HIGH, L.VERY_HIGH, L.HIGH, L.MEDIUM, L.LOW, L.MEDIUM, L.VERY_HIGH, L.LOW, L.HIGH]
    counts = [lr.update(lv, i / HZ).switches_in_window for i, lv in enumerate(seq)]
    #          M  H  VH  H  M  L  M  VH  L  H
    assert counts == [0, 1, 1, 1, 2, 2, 2, 3, 3, 3]


def test_switches_leave_the_window():
    lr = learner(window_s=1.0, switch_threshold=100)
    lr.update(L.MEDIUM, 0.0)
    lr.update(L.HIGH, 0.1)
    assert lr.update(L.HIGH, 1.05).switches_in_window == 1
    assert lr.update(L.HIGH, 1.1).switches_in_window == 0     # exactly window_s old: gone


def test_threshold_switches_within_the_window_trigger_and_hold():
    lr = learner(window_s=2.0, switch_threshold=3, hold_s=1.0)
    t = 0.0
    for lv in (L.MEDIUM, L.HIGH, L.MEDIUM):
        assert not lr.update(lv, t).learned
        t += 0.5
    s = lr.update(L.HIGH, t)           # third switch at t = 1.5
    assert s.learned and s.switches_in_window == 3
    assert lr.update(L.LOW, 2.49).learned
    assert not lr.update(L.LOW, 2.5).learned


def test_same_switches_spread_out_do_not_trigger():
    lr = learner(window_s=5.0, switch_threshold=4)
    t = 0.0
    for i in range(20):                # a switch every 2 s: at most 3 in any 5 s window
        s = lr.update(L.HIGH if i % 2 else L.MEDIUM, t)
        assert not s.learned
        t += 2.0


def test_time_must_not_go_backwards_and_reset_forgets():
    lr = learner(switch_threshold=2)
    lr.update(L.MEDIUM, 1.0)
    lr.update(L.HIGH, 1.1)
    assert lr.update(L.MEDIUM, 1.2).learned
    with pytest.raises(ValueError, match="backwards"):
        lr.update(L.MEDIUM, 0.5)
    with pytest.raises(ValueError, match="finite"):
        lr.update(L.MEDIUM, float("nan"))
    lr.reset()
    s = lr.update(L.MEDIUM, 0.0)
    assert not s.learned and s.switches_in_window == 0


def test_deterministic():
    levels = script((300, alternate(7)), (400, L.LOW))
    assert run(levels) == run(levels)
