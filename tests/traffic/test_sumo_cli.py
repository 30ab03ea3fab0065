"""`eeec sumo` from the command line, and what it does with bad input."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

EEEC = [sys.executable, "-m", "eeec.cli"]


def _run(args, **kw):
    return subprocess.run(EEEC + ["sumo", *args], capture_output=True, text=True, timeout=kw.pop("timeout", 300), **kw)


def test_default_run_writes_summary_trajectories_and_plot(tmp_path):
    r = _run(["--duration", "30", "--out", str(tmp_path / "run"), "--quiet"])
    assert r.returncode == 0, r.stderr
    assert "ring (passenger), eeec at 50 %" in r.stdout and "collisions 0" in r.stdout
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["scenario"] == "ring" and s["controlled"] == 11
    assert (tmp_path / "run" / "trajectories.csv.gz").stat().st_size > 1000
    assert (tmp_path / "run" / "timespace.png").exists()


def test_list_shows_scenarios_and_profiles():
    r = _run(["--list"])
    assert r.returncode == 0
    for name in ("ring", "ring_idm", "highway", "platoon", "type2", "prototype", "passenger"):
        assert name in r.stdout


@pytest.mark.parametrize("args, needle", [
    (["--penetration", "1.5"], "--penetration 1.5"),
    (["--controller", "magic"], "--controller 'magic'"),
    (["--controller", "idm", "--v2v"], "only EEEC vehicles express fear"),
    (["no_such_scenario"], "scenario 'no_such_scenario': no such file or shipped scenario"),
    (["--seeds", "0", "--report", "x.md"], "--seeds 0"),
])
def test_bad_arguments_are_named(args, needle):
    r = _run(args + ["--duration", "5"])
    assert r.returncode != 0
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_gui_without_a_display_says_so():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = _run(["--gui", "--duration", "5"], env=env)
    assert r.returncode == 4
    assert "--gui needs a display" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("content, needle", [
    ("hello, not a network", "Error: invalid document structure"),          # SUMO's own message
    ('<net version="1.20"><edge id="a" from="x" to="y"><lane id="a_0" index="0" speed="x" length="10" '
     'shape="0,0 10,0"/></edge></net>', "Invalid Number Format"),
    ("<net><edge id=", "SUMO crashed loading it (SIGSEGV)"),                  # SUMO 1.28 segfaults, silently
])
def test_a_broken_network_shows_sumos_error_and_does_not_hang(tmp_path, content, needle):
    net = tmp_path / "broken.net.xml"
    net.write_text(content)
    sc = tmp_path / "s.toml"
    sc.write_text(f'kind = "ring"\nnetwork = "{net}"\nduration_s = 10\n')
    t0 = time.monotonic()
    r = _run([str(sc)], timeout=120)
    assert time.monotonic() - t0 < 100
    assert r.returncode == 4, r.stderr
    assert needle in r.stderr and str(net) in r.stderr
    assert "Traceback" not in r.stderr


def test_sumo_not_installed_says_how_to_install_it(tmp_path):
    # a Python that cannot import SUMO's packages and has no SUMO_HOME
    (tmp_path / "sitecustomize.py").write_text(
        "import sys\nclass _Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('sumo', 'libsumo', 'traci', 'sumolib'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, _Block())\n")
    env = {k: v for k, v in os.environ.items() if k != "SUMO_HOME"}
    env["PYTHONPATH"] = str(tmp_path) + os.pathsep + env.get("PYTHONPATH", "")
    r = _run(["--duration", "5"], env=env)
    assert r.returncode == 3
    assert "pip install 'eeec[sumo]'" in r.stderr
    assert "Traceback" not in r.stderr


def _children(pid):
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def test_sumo_dying_mid_run_exits_non_zero_with_the_reason(tmp_path):
    p = subprocess.Popen(EEEC + ["sumo", "ring", "--backend", "traci", "--duration", "600", "--out",
                                 str(tmp_path / "r")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sumo_pid = None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and sumo_pid is None:
            for c in _children(p.pid):
                try:
                    if "rou.xml" in Path(f"/proc/{c}/cmdline").read_text():   # the run, not the network check
                        sumo_pid = c
                except OSError:
                    pass
            time.sleep(0.1)
        assert sumo_pid is not None, "SUMO never started"
        time.sleep(1.0)               # let it run a little
        os.kill(sumo_pid, signal.SIGKILL)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 4
    assert "SUMO stopped at t =" in err and "SIGKILL" in err
    assert "Traceback" not in err


def test_the_same_seed_gives_the_same_run_in_any_process(tmp_path):
    """Nothing may depend on the process's hash seed (a set's iteration order): two processes with
    different PYTHONHASHSEED run the highway (aggressive brakes, V2V loss draws) to the same summary."""
    out = []
    for hs in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=hs)
        r = _run(["highway", "--duration", "150", "--penetration", "0.5", "--v2v", "--json", "--no-plots",
                  "--out", str(tmp_path / hs)], env=env)
        assert r.returncode == 0, r.stderr
        out.append(json.loads(r.stdout))
    assert out[0]["vehicles"] > 20 and out[0]["v2v_counters"]["rx_accepted"] > 0
    assert out[0] == out[1]
