"""The bench and `eeec run` start without the reference fuzzy backend: scikit-fuzzy pulls in
scipy and matplotlib (0.8 s of a 3 s bench run's start-up); only the skfuzzy backend and the
tests that compare against it need it, and it loads on the backend's first use."""
from __future__ import annotations

import subprocess
import sys

HEAVY = ("skfuzzy", "matplotlib", "scipy")


def _loaded_after(code: str) -> set[str]:
    probe = code + "\nimport sys\nprint(' '.join(m for m in %r if m in sys.modules))" % (HEAVY,)
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, check=True)
    return set(out.stdout.split())


def test_the_fast_fuzzy_backend_does_not_load_skfuzzy():
    loaded = _loaded_after("from eeec.controller_registry import make_controller\n"
                           "c = make_controller('eeec', None, None)\n"
                           "from eeec.fuzzy import make_engine\n")
    assert loaded == set()


def test_the_reference_backend_still_loads_it_and_agrees():
    loaded = _loaded_after("from eeec.fuzzy import make_engine\n"
                           "from eeec.fuzzy.model import load_model\n"
                           "m = load_model()\n"
                           "s = next(iter(m.systems))\n"
                           "a = make_engine(m, 'skfuzzy').evaluate(s, 0.3, 0.6)\n"
                           "b = make_engine(m, 'fast').evaluate(s, 0.3, 0.6)\n"
                           "assert abs(a - b) < 1e-6, (a, b)\n")
    assert "skfuzzy" in loaded


def test_an_emulated_bench_run_does_not_load_simavr_or_the_live_view():
    # sim_bench.hil / sim_bench.avr (simavr's side) and the live view's server (asyncio) are start-up
    # time an emulated run without --ui never uses
    probe = ("import sys\nfrom eeec.cli import build_parser\nbuild_parser('bench')\n"
             "from sim_bench.bench import make_rig\n"
             "print(' '.join(m for m in ('sim_bench.hil', 'sim_bench.avr', 'eeec.ui.server', 'asyncio') "
             "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split() == []
