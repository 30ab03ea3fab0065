"""Cross-check of the IDM and ACC baselines against SUMO's own car-following models.

    python -m sim_bench.studies.sumo_xcheck          # prints the RMS speed difference per model

SUMO (eclipse-sumo + libsumo from PyPI, the `[sumo]` extra) drives a leader along a 60 s
stop-and-go speed trajectory on one straight lane; a follower with carFollowModel IDM or
ACC follows it. Our model (eeec.baselines.idm / .acc) is then given the same leader
states, step by step, from the follower's first SUMO state on, and integrated as SUMO
integrates (Euler: v' = clamp(v_model, vehicle limits), x' = x + v' dt). The follower
speed series must agree: the RMS difference is the figure (target <= 0.05 m/s).

The vehicle-type attributes below are the one source of the parameters of both sides.
Full scale here: SUMO's models with their own units, not the platform's.
"""
from __future__ import annotations

import math
import os
import pathlib
import subprocess
import tempfile
from dataclasses import dataclass
from eeec.baselines.acc import ACCModel, ACCParams
from eeec.baselines.idm import IDMParams, idm_accel
from eeec.baselines.params import load_params
from eeec.plant import closed_loop

STEP_S = 0.1
DURATION_S = 60.0
LANE_LENGTH_M = 3000.0
START_GAP_M = 30.0
START_SPEED_MPS = 15.0

LEADER_TYPE = {"id": "lead", "length": 5.0, "minGap": 2.5, "accel": 3.0, "decel": 4.5, "emergencyDecel": 9.0,
               "maxSpeed": 30.0, "speedFactor": 1.0, "speedDev": 0.0, "sigma": 0.0}
FOLLOWER_TYPES = {
    "IDM": {"id": "idm", "carFollowModel": "IDM", "length": 5.0, "minGap": 2.0, "accel": 1.0, "decel": 1.5,
            "emergencyDecel": 9.0, "maxSpeed": 20.0, "tau": 1.5, "delta": 4.0, "speedFactor": 1.0,
            "speedDev": 0.0, "sigma": 0.0},
    "ACC": {"id": "acc", "carFollowModel": "ACC", "length": 5.0, "minGap": 2.5, "accel": 1.5, "decel": 2.0,
            "emergencyDecel": 9.0, "maxSpeed": 20.0, "tau": 1.2, "speedFactor": 1.0, "speedDev": 0.0,
            "sigma": 0.0},
}


def leader_speed(t: float) -> float:
    """The leader's stop-and-go trajectory (m/s): cruise, brake to a stop, wait, go, twice."""
    segments = [(10.0, 0.0), (6.0, -2.5), (6.0, 0.0), (10.0, 1.5), (8.0, 0.0), (5.0, -3.0), (5.0, 0.0),
                (10.0, 1.5)]
    v = START_SPEED_MPS
    for d, a in segments:
        if t <= d:
            return max(0.0, min(LEADER_TYPE["maxSpeed"], v + a * t))
        v = max(0.0, min(LEADER_TYPE["maxSpeed"], v + a * d))
        t -= d
    return v


@dataclass
class Trace:
    t: list[float]
    x_lead: list[float]       # leader front position on the lane
    v_lead: list[float]
    x_follow: list[float]
    v_follow: list[float]


def _net(work: pathlib.Path) -> pathlib.Path:
    from sumo import SUMO_HOME

    (work / "n.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/>'
                                    f'<node id="b" x="{LANE_LENGTH_M:g}" y="0"/></nodes>')
    (work / "e.edg.xml").write_text('<edges><edge id="road" from="a" to="b" numLanes="1" speed="50"/></edges>')
    net = work / "road.net.xml"
    subprocess.run([os.path.join(SUMO_HOME, "bin", "netconvert"), "--node-files", str(work / "n.nod.xml"),
                    "--edge-files", str(work / "e.edg.xml"), "-o", str(net), "--no-warnings"],
                   check=True, capture_output=True)
    return net


def _vtype(attrs: dict) -> str:
    return "<vType " + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + "/>"


def run_sumo(model: str) -> Trace:
    """SUMO's follower behind the scripted leader (libsumo in-process)."""
    import libsumo as traci

    ftype = FOLLOWER_TYPES[model]
    with tempfile.TemporaryDirectory(prefix="eeec-sumo-") as tmp:
        work = pathlib.Path(tmp)
        net = _net(work)
        lead_pos = START_GAP_M + ftype["length"] * 0 + LEADER_TYPE["length"] + 20.0
        (work / "r.rou.xml").write_text(
            "<routes>" + _vtype(LEADER_TYPE) + _vtype(ftype) + '<route id="r" edges="road"/>'
            f'<vehicle id="leader" type="lead" route="r" depart="0" departPos="{lead_pos:g}" '
            f'departSpeed="{START_SPEED_MPS:g}"/>'
            f'<vehicle id="follower" type="{ftype["id"]}" route="r" depart="0" departPos="20" '
            f'departSpeed="{START_SPEED_MPS:g}"/></routes>')
        traci.start(["sumo", "-n", str(net), "-r", str(work / "r.rou.xml"), "--step-length", f"{STEP_S:g}",
                     "--no-step-log", "true", "--no-warnings", "true", "--collision.action", "warn"])
        try:
            tr = Trace([], [], [], [], [])
            traci.simulationStep()
            traci.vehicle.setSpeedMode("leader", 0)   # the leader follows its script exactly
            k = 0
            while k * STEP_S < DURATION_S:
                k += 1
                traci.vehicle.setSpeed("leader", leader_speed(k * STEP_S))
                traci.simulationStep()
                tr.t.append(traci.simulation.getTime())
                tr.x_lead.append(traci.vehicle.getLanePosition("leader"))
                tr.v_lead.append(traci.vehicle.getSpeed("leader"))
                tr.x_follow.append(traci.vehicle.getLanePosition("follower"))
                tr.v_follow.append(traci.vehicle.getSpeed("follower"))
        finally:
            traci.close()
    return tr


def _our_model(model: str):
    """Our baseline with the follower's vType attributes (the same numbers SUMO got)."""
    f = FOLLOWER_TYPES[model]
    if model == "IDM":
        p = load_params(IDMParams, "idm", {"desired_speed_mps": f["maxSpeed"], "time_headway_s": f["tau"],
                                           "min_gap_m": f["minGap"], "max_accel_mps2": f["accel"],
                                           "comfort_decel_mps2": f["decel"], "delta": f["delta"],
                                           "max_decel_mps2": f["emergencyDecel"]})

        def v_next(gap, v, vl, dt):
            return max(0.0, v + idm_accel(p, v, gap, vl) * dt), False
        return v_next
    # SUMO's ACC defaults at full scale: acc.toml's gains, SUMO's thresholds and margins unscaled
    p = load_params(ACCParams, "acc", {
        "desired_speed_mps": f["maxSpeed"], "headway_s": f["tau"], "speed_ctrl_gap_m": 120.0,
        "gap_ctrl_gap_m": 100.0, "min_gap_m": f["minGap"], "margin_m": 2.0,
        "margin_v1_mps": 10.8, "margin_v2_mps": 15.0, "margin_c1_m2ps": 75.0, "margin_c2_m": 5.0,
        "override_mps": 0.0, "override_decel_mps2": f["decel"], "override_lead_decel_mps2": LEADER_TYPE["decel"],
        "max_accel_mps2": f["accel"], "max_decel_mps2": f["emergencyDecel"]})
    m = ACCModel(p)

    def v_next(gap, v, vl, dt):
        vn, _law, override = m.next_speed(gap, v, vl, dt)
        return vn, override
    return v_next


@dataclass(frozen=True)
class FollowerState:
    k: int                  # the trace's step
    x_m: float              # our follower's front on the lane
    speed_mps: float
    gap_m: float            # bumper to bumper to SUMO's leader at step k
    lead_speed_mps: float


class Replay:
    """A plant (eeec.plant): our follower on SUMO's lane behind the leader SUMO recorded; a step
    takes the speed the model wants and applies SUMO's vehicle limits (MSCFModel::finalizeSpeed,
    Euler update)."""

    def __init__(self, tr: Trace, follower: dict) -> None:
        self.trace = tr
        self.follower = follower
        self.k = 0
        self.x = tr.x_follow[0]
        self.v = tr.v_follow[0]
        self.t = tr.t[0]

    @property
    def state(self) -> FollowerState:
        tr = self.trace
        return FollowerState(self.k, self.x, self.v, tr.x_lead[self.k] - LEADER_TYPE["length"] - self.x,
                             tr.v_lead[self.k])

    def step(self, dt: float, wanted_mps: float) -> FollowerState:
        f = self.follower
        v_max = min(self.v + f["accel"] * dt, f["maxSpeed"])
        v_min = max(0.0, self.v - f["emergencyDecel"] * dt)
        self.v = min(max(wanted_mps, v_min), v_max)
        self.x += self.v * dt
        self.k += 1
        self.t = self.trace.t[self.k]
        return self.state


def replay(model: str, tr: Trace) -> tuple[list[float], int]:
    """Our follower through SUMO's leader states; returns its speeds (aligned with tr) and how
    often the model's emergency override fired."""
    step = _our_model(model)
    plant = Replay(tr, FOLLOWER_TYPES[model])
    overrides = 0

    def decide(s: FollowerState) -> float:
        nonlocal overrides
        vp, over = step(s.gap_m, s.speed_mps, s.lead_speed_mps, STEP_S)
        overrides += int(over)
        return vp

    speeds = [s.speed_mps for s, _ in closed_loop(plant, decide, STEP_S, running=lambda s: s.k < len(tr.t) - 1)]
    return speeds + [plant.v], overrides


def rms(a: list[float], b: list[float]) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)) / len(a))


def crosscheck(model: str) -> dict:
    tr = run_sumo(model)
    ours, overrides = replay(model, tr)
    return {"model": model, "steps": len(tr.t), "step_s": STEP_S, "rms_speed_mps": rms(ours, tr.v_follow),
            "max_abs_speed_mps": max(abs(x - y) for x, y in zip(ours, tr.v_follow)),
            "min_follower_speed_mps": min(tr.v_follow), "override_steps": overrides,
            "leader_stops": sum(1 for a, b in zip(tr.v_lead, tr.v_lead[1:]) if a > 0.0 and b == 0.0)}


def main() -> int:
    for model in FOLLOWER_TYPES:
        r = crosscheck(model)
        print(f"{model}: RMS speed difference {r['rms_speed_mps']:.2e} m/s (max {r['max_abs_speed_mps']:.2e}) over "
              f"{r['steps']} steps of {r['step_s']:g} s, leader stops {r['leader_stops']}, "
              f"override steps {r['override_steps']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
