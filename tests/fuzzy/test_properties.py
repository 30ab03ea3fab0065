"""Properties of the shipped model a user relies on (fast backend, which equals the reference)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st


unit = st.floats(0.0, 1.0, allow_nan=False)
anything = st.floats(-5.0, 5.0, allow_nan=False)
SETTINGS = settings(max_examples=150, deadline=None)
PEAKS = [0.0, 0.25, 0.5, 0.75, 1.0]

# (system, input axis, +1 rising / -1 falling, worst dip measured on a 1001 x 1001 grid + margin).
# Every rule table is monotone, but min/max/centroid inference is not exactly monotone between
# the term peaks: where a rule's cut shrinks while a neighbour's grows, the centroid can step back
# a little (worst: undesirability falls 0.059 as ImpGoal goes 0.875 -> 1.0 at AchGoal ~ 0.98).
MONOTONE = [
    ("undesirability", 0, +1, 0.06),   # more important goal -> more undesirable
    ("undesirability", 1, -1, 0.025),  # better achieved goal -> less undesirable
    ("likelihood", 0, -1, 0.035),      # larger gap -> less likely
    ("likelihood", 1, +1, 0.035),      # faster -> more likely
    ("ig", 0, +1, 0.025),              # surer scene -> stronger
    ("ig", 1, +1, 0.03),               # closer -> stronger
]


@pytest.mark.parametrize("system", ["undesirability", "likelihood", "ig"])
@SETTINGS
@given(x1=anything, x2=anything)
def test_outputs_stay_between_the_extreme_terms(fast, system, x1, x2):
    # centroid of a lone shoulder triangle on [0, 1] is 1/12 (or 11/12): never 0 or 1 exactly
    y = fast.evaluate(system, x1, x2)
    assert 1 / 12 - 1e-12 <= y <= 11 / 12 + 1e-12


@pytest.mark.parametrize("system,axis,sign,dip", MONOTONE, ids=[f"{m[0]}-{m[1]}" for m in MONOTONE])
@SETTINGS
@given(a=unit, b=unit, other=unit)
def test_monotone_up_to_the_measured_dip(fast, system, axis, sign, dip, a, b, other):
    lo, hi = min(a, b), max(a, b)
    args_lo = (lo, other) if axis == 0 else (other, lo)
    args_hi = (hi, other) if axis == 0 else (other, hi)
    assert sign * (fast.evaluate(system, *args_hi) - fast.evaluate(system, *args_lo)) >= -dip


@pytest.mark.parametrize("system,axis,sign,dip", MONOTONE, ids=[f"{m[0]}-{m[1]}" for m in MONOTONE])
def test_exactly_monotone_at_the_term_peaks(fast, system, axis, sign, dip):
    # at the peaks one rule fires alone, so the output is that rule's term centroid
    y = fast.evaluate(system, *np.meshgrid(PEAKS, PEAKS, indexing="ij"))
    steps = sign * np.diff(y, axis=axis)
    assert (steps >= -1e-12).all()


def test_the_largest_dip_is_real_in_the_reference(reference):
    ref = reference
    before, after = ref.evaluate("undesirability", 0.875, 0.978), ref.evaluate("undesirability", 1.0, 0.978)
    assert 0.055 < before - after < 0.06


@SETTINGS
@given(x1=anything, x2=anything)
def test_scalar_and_array_paths_agree(fast, x1, x2):
    arr = fast.evaluate("likelihood", np.array([x1, 0.5]), np.array([x2, 0.5]))
    assert arr[0] == pytest.approx(fast.evaluate("likelihood", x1, x2), abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(x1=unit, x2=unit, system=st.sampled_from(["undesirability", "likelihood", "ig"]))
def test_fast_equals_reference_anywhere(fast, reference, system, x1, x2):
    assert fast.evaluate(system, x1, x2) == pytest.approx(reference.evaluate(system, x1, x2), abs=1e-9)
