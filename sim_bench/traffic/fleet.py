"""The vehicles our controllers drive in traffic: percepts in, accelerations out, for all at once.

`Fleet(controller, profile, capacity)` gives each controlled SUMO vehicle a slot. EEEC
vehicles are stepped together by `BatchEEEC` (one call per step); a baseline gets one
`Controller` instance per vehicle through the same Percept/Command interface the bench
uses. A Command becomes an acceleration as on the bench: a brake level b brakes at
b x the platform's full brake, the throttle side is capped by the profile's acceleration,
and the result acts after the profile's actuation delay.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from eeec.baselines.catalogue import BASELINES
from eeec.baselines.params import load_params
from eeec.controller import Percept
from eeec.controller_registry import controllers

from .profiles import Profile

__all__ = ["Fleet", "BASELINES", "controller_names", "FleetOutput"]

# SUMO's own car-following models, driving the "controlled" vehicles with no TraCI control:
# the anchors (ACC vs CACC, Milanes et al. 2014) and the cost reference of the benchmark
SUMO_MODELS = ("sumo:IDM", "sumo:ACC", "sumo:CACC", "sumo:Krauss")


def controller_names() -> list[str]:
    """The registry's controllers with a batch twin, the baselines (one Controller a vehicle), SUMO's own."""
    return [n for n, s in controllers().items() if s.batch is not None] + [*BASELINES, *SUMO_MODELS]


@dataclass
class FleetOutput:
    accel: np.ndarray          # what acts on the wheels this step (after the delay and the limits)
    fear: np.ndarray           # EEEC: fear intensity; NaN for the baselines
    level: np.ndarray          # EEEC: level 0..4; -1 for the baselines
    braking: np.ndarray        # bool: the brake is commanded


class Fleet:
    def __init__(self, controller: str, profile: Profile, capacity: int, desired_speed_mps: float,
                 step_s: float) -> None:
        if controller not in controller_names():
            raise ValueError(f"--controller {controller!r}: unknown in traffic (known: {', '.join(controller_names())})")
        self.name = controller
        self.profile = profile
        self.capacity = capacity
        self.step_s = step_s
        self.desired = desired_speed_mps
        self.sumo_model = controller.startswith("sumo:")
        self._batch = None
        self._ctrl: list = [None] * capacity
        spec = None if self.sumo_model else controllers().get(controller)
        if spec is not None and spec.batch is not None:   # its batch twin; the platform's brake is the profile's
            self._batch = spec.batch(capacity, profile.controller_overrides(controller, desired_speed_mps),
                                     profile.agent_config(desired_speed_mps), profile.vehicle.brake_max_mps2)
        delay = int(round(profile.vehicle.actuation_delay_s / step_s))
        self._pipe: deque[np.ndarray] = deque(np.zeros(capacity) for _ in range(delay))
        self.free = list(range(capacity - 1, -1, -1))
        self.slot: dict[str, int] = {}

    # ------------------------------------------------------------------ slots
    def add(self, vid: str) -> int:
        if not self.free:
            raise RuntimeError(f"fleet full ({self.capacity} vehicles)")
        s = self.free.pop()
        self.slot[vid] = s
        if self._batch is not None:
            self._batch.reset(np.array([s]))
        elif not self.sumo_model:
            self._ctrl[s] = self._make_baseline()
        for stage in self._pipe:
            stage[s] = 0.0
        return s

    def remove(self, vid: str) -> None:
        s = self.slot.pop(vid, None)
        if s is not None:
            self.free.append(s)
            self._ctrl[s] = None

    def _make_baseline(self):
        b = BASELINES[self.name]
        params = load_params(b.params_class(), b.data, self.profile.controller_overrides(self.name, self.desired))
        return b.controller_class()(params)

    # ------------------------------------------------------------------ one step
    def step(self, t: float, front: np.ndarray, closing: np.ndarray, conf: np.ndarray, ego: np.ndarray,
             ahead_fear: np.ndarray | None) -> FleetOutput:
        """Arrays over all slots (unused slots: NaN front, 0 speed)."""
        v = self.profile.vehicle
        n = self.capacity
        fear = np.full(n, np.nan)
        level = np.full(n, -1)
        if self._batch is not None:
            d = self._batch.step(front, ego, closing, t, confidence=conf, ahead_fear=ahead_fear)
            accel_cmd, brake = d.accel_mps2, d.brake
            fear, level = d.fear_intensity, d.level
        else:
            accel_cmd = np.zeros(n)
            brake = np.zeros(n)
            for s, c in enumerate(self._ctrl):
                if c is None:
                    continue
                f = front[s]
                p = Percept(front_m=None if math.isnan(f) else float(f), ego_speed_mps=float(ego[s]),
                            closing_speed_mps=float(closing[s]), confidence=float(conf[s]))
                cmd = c.step(p, t).command
                accel_cmd[s], brake[s] = cmd.accel_mps2, cmd.brake
        a = np.minimum(np.where(brake > 0.0, np.minimum(accel_cmd, -brake * v.brake_max_mps2), accel_cmd),
                       v.accel_max_mps2)
        a = np.maximum(a, -v.brake_max_mps2)
        if self._pipe:
            self._pipe.append(a)
            a = self._pipe.popleft()
        return FleetOutput(accel=a, fear=fear, level=level, braking=brake > 0.0)
