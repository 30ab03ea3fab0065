"""Fear levels: crisp boundaries from Tables 8-10 and downward hysteresis."""
from __future__ import annotations

from hypothesis import given, settings, strategies as st

from eeec.amygdala import Config, FearLevel, LevelTracker, classify

B = Config().levels.boundaries


def test_labels_are_the_papers_names():
    assert [lv.label for lv in FearLevel] == ["Very Low", "Low", "Medium", "High", "Very High"]


def test_default_boundaries_are_overlap_midpoints_of_tables_8_to_10():
    overlaps = [(0.1, 0.24), (0.25, 0.5), (0.51, 0.73), (0.76, 0.9)]
    assert B == tuple(round((a + b) / 2, 3) for a, b in overlaps)


def test_every_fear_value_the_paper_names_lands_in_the_level_it_names():
    # section 5.2 (Table 11, fear / 100) and section 6 A
    named = {0.06: "Very Low", 0.16: "Very Low", 0.1: "Very Low", 0.25: "Low", 0.26: "Low", 0.36: "Low",
             0.49: "Medium", 0.5: "Medium", 0.66: "High", 0.76: "High"}
    for value, label in named.items():
        assert classify(value, B).label == label, value
    assert classify(0.71, B) >= FearLevel.HIGH  # the paper's "very high" 0.71


def test_boundary_value_belongs_to_the_level_above():
    assert [classify(b, B) for b in B] == [FearLevel.LOW, FearLevel.MEDIUM, FearLevel.HIGH, FearLevel.VERY_HIGH]
    assert classify(0.0, B) == FearLevel.VERY_LOW and classify(1.0, B) == FearLevel.VERY_HIGH


def test_tracker_rises_at_once_and_falls_only_past_the_hysteresis():
    tr = LevelTracker(B, hysteresis=0.05)
    assert tr.update(0.63) == FearLevel.HIGH          # up: immediate
    assert tr.update(0.58) == FearLevel.HIGH          # 0.04 below 0.62: still High
    assert tr.update(0.569) == FearLevel.MEDIUM       # more than 0.05 below: Medium
    assert tr.update(0.05) == FearLevel.VERY_LOW      # a big drop goes all the way
    tr.reset()
    assert tr.level == FearLevel.VERY_LOW


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 0.049), min_size=1, max_size=40))
def test_noise_smaller_than_the_hysteresis_never_lowers_the_level(noise):
    tr = LevelTracker(B, hysteresis=0.05)
    assert tr.update(0.62) == FearLevel.HIGH
    assert all(tr.update(0.62 - n) == FearLevel.HIGH for n in noise)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.0, 0.1))
def test_tracker_is_never_below_the_crisp_level(x, h):
    tr = LevelTracker(B, hysteresis=h)
    tr.update(1.0)
    assert tr.update(x) >= classify(x, B)
