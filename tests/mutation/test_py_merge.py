"""Partial mutmut runs merged per function: a mutant id names the same change only while its
function is unchanged."""
from __future__ import annotations

from sim_bench.mutation.py_merge import changed_functions, merge

F = "eeec.daemon.core.xǁDaemonCoreǁ_f__mutmut_"
G = "eeec.daemon.core.xǁDaemonCoreǁ_g__mutmut_"
H = "eeec.daemon.core.xǁDaemonCoreǁ_h__mutmut_"


def rec(i, status, diff=None):
    r = {"id": i, "status": status}
    if diff:
        r["diff"] = diff
    return r


def test_unchanged_functions_keep_old_results_and_changed_ones_take_only_their_own_diffs():
    old = [rec(F + "1", "killed"), rec(F + "2", "survived", "-a\n+b"),
           rec(G + "1", "killed"), rec(G + "2", "survived", "-x\n+y"),
           rec(H + "1", "not_checked")]
    current = [rec(F + "1", "not_checked"), rec(F + "2", "not_checked"),
               rec(G + "1", "not_checked"), rec(G + "2", "not_checked"), rec(G + "3", "not_checked"),
               rec(H + "1", "not_checked"), rec(H + "2", "not_checked")]
    runs = [[rec(F + "2", "killed"),                       # F unchanged: a survivor re-run
             rec(G + "3", "killed", "-x\n+y"),             # G changed: the old survivor's change, renumbered
             rec(H + "1", "killed"), rec(H + "2", "survived", "-p\n+q")]]
    changed = {G[:-len("__mutmut_")]}
    out, kept = merge(old, runs, current, changed)
    by = {r["id"]: r["status"] for r in out}
    assert by == {F + "1": "killed", F + "2": "killed",               # old result kept, re-run taken
                  G + "1": "killed", G + "3": "killed",               # old records, the re-run replaces its twin
                  H + "1": "killed", H + "2": "survived"}             # run now: the current mutants
    assert kept == [G[:-len("__mutmut_")]]


def test_changed_functions_are_found_by_their_source():
    old = "def a():\n    return 1\n\nclass C:\n    def m(self):\n        return 2\n"
    new = "def a():\n    return 1\n\nclass C:\n    def m(self):\n        return 3\n\n    def n(self):\n        pass\n"
    assert changed_functions(old, new, "core") == {"eeec.daemon.core.xǁCǁm", "eeec.daemon.core.xǁCǁn"}
