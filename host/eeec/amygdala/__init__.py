"""The artificial amygdala of EEEC_Agent: appraisal, fear, levels, driving rules, learning.

    from eeec.amygdala import EEECAgent, load_config
    agent = EEECAgent(load_config("my.toml"))
    decision = agent.step(percept, t)      # decision.details["level_name"], ["rule"], ...
"""
from .agent import DETAIL_KEYS, EEECAgent
from .appraisal import Appraisal, appraise, stopping_sight_distance
from .config import Config, ConfigError, config_from_dict, load_config
from .fear import FearComputer, FearResult
from .learning import LearnerState, TrafficPatternLearner
from .levels import FearLevel, LevelTracker, classify
from .rules import Rule, command_for, select_rule

__all__ = [
    "Appraisal", "Config", "ConfigError", "DETAIL_KEYS", "EEECAgent", "FearComputer", "FearLevel",
    "FearResult", "LearnerState", "LevelTracker", "Rule", "TrafficPatternLearner", "appraise",
    "classify", "command_for", "config_from_dict", "load_config", "select_rule",
    "stopping_sight_distance",
]
