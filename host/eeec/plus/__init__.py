"""eeec-plus: the paper's appraisal, fear and levels driving a gap law (docs/eeec-plus.md).

    from eeec.plus import EEECPlus, BatchEEECPlus, load_plus_params
"""
from .agent import EEECPlus
from .batch import BatchEEECPlus
from .params import EEECPlusParams, load_plus_params

__all__ = ["EEECPlus", "BatchEEECPlus", "EEECPlusParams", "load_plus_params"]
