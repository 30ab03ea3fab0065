"""eeec-plus's parameters as data (eeec/baselines/data/eeec_plus.toml, each key with its source)."""
from __future__ import annotations

from dataclasses import dataclass

from eeec.baselines.params import load_params, param

DATA = "eeec_plus"


@dataclass(frozen=True)
class EEECPlusParams:
    desired_speed_mps: float = param(0.0, 100.0, lo_open=True)
    min_gap_m: float = param(0.0, 100.0)
    max_accel_mps2: float = param(0.0, 10.0, lo_open=True)
    delta: float = param(0.0, 20.0, lo_open=True)
    headway_calm_s: float = param(0.0, 10.0)
    headway_fear_s: float = param(0.0, 10.0)
    headway_rise_decel_mps2: float = param(0.0, 10.0)
    comfort_decel_calm_mps2: float = param(0.0, 20.0, lo_open=True)
    comfort_decel_fear_mps2: float = param(0.0, 20.0, lo_open=True)
    aggressive_min_level: int = param(0, 4, kind=int)
    reaction_time_s: float = param(0.0, 5.0)
    guard_brake_fraction: float = param(0.0, 1.0, lo_open=True)
    lead_brake_fraction: float = param(0.0, 2.0, lo_open=True)
    guard_margin_m: float = param(0.0, 10.0)
    guard_release_m: float = param(0.0, 10.0)
    opening_release_mps: float = param(0.0, 10.0)
    stop_speed_mps: float = param(0.0, 1.0)
    side_heading_deg: float = param(15.0, 90.0)
    side_half_angle_deg: float = param(0.0, 45.0)
    side_window_s: float = param(0.0, 2.0, lo_open=True)
    side_min_samples: int = param(2, 20, kind=int)
    side_max_range_m: float = param(0.0, 100.0, lo_open=True)
    side_noise_mps: float = param(0.0, 5.0)
    lane_margin_m: float = param(0.0, 5.0)
    walker_depth_m: float = param(0.0, 5.0)
    conflict_slack_s: float = param(0.0, 10.0)
    ego_length_m: float = param(0.0, 30.0)
    side_hold_s: float = param(0.0, 5.0)

    def check(self) -> str | None:
        if self.headway_fear_s < self.headway_calm_s:
            return (f"headway_fear_s = {self.headway_fear_s:g} must be >= headway_calm_s = {self.headway_calm_s:g}: "
                    "fear keeps a longer gap, never a shorter one")
        if self.side_half_angle_deg >= self.side_heading_deg:
            return (f"side_half_angle_deg = {self.side_half_angle_deg:g} must be < side_heading_deg = "
                    f"{self.side_heading_deg:g}: a corner beam that reaches into the lane is not a side sonar")
        return None


def load_plus_params(override=None) -> EEECPlusParams:
    """The shipped parameters, with `override` (a TOML path or a mapping) replacing keys."""
    return load_params(EEECPlusParams, DATA, override)
