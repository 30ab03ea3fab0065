"""The baseline controllers, registered here once: the controller registry (eeec run, the bench,
compare), the SUMO fleet and the traffic profiles all build them from this table. A new baseline
is its module in eeec/baselines/, its data file in eeec/baselines/data/ and a row here."""
from __future__ import annotations

import dataclasses
import importlib
from typing import NamedTuple


class Baseline(NamedTuple):
    module: str          # in eeec.baselines
    cls: str             # the Controller class
    params_cls: str      # its parameter dataclass
    data: str            # eeec/baselines/data/<data>.toml: the shipped parameters, each with its source
    description: str

    def controller_class(self) -> type:
        return getattr(importlib.import_module(f"eeec.baselines.{self.module}"), self.cls)

    def params_class(self) -> type:
        return getattr(importlib.import_module(f"eeec.baselines.{self.module}"), self.params_cls)

    def speed_key(self) -> str:
        """Its parameter for the cruise speed a platform or scenario sets: a cruise controller's set
        speed, else a car-following model's desired speed."""
        names = {f.name for f in dataclasses.fields(self.params_class())}
        return "set_speed_mps" if "set_speed_mps" in names else "desired_speed_mps"


BASELINES = {b_name: b for b_name, b in (
    ("idm", Baseline("idm", "IDMController", "IDMParams", "idm", "Intelligent Driver Model (Treiber et al. 2000)")),
    ("acc", Baseline("acc", "ACCController", "ACCParams", "acc",
                     "ACC after Milanes & Shladover 2014, as SUMO's MSCFModel_ACC")),
    ("aeb", Baseline("aeb", "AEBController", "AEBParams", "aeb",
                     "TTC-staged AEB (2.6/1.6/0.6 s) over a cruise controller")),
    ("acc-aeb", Baseline("acc_aeb", "ACCAEBController", "ACCParams", "acc_aeb",
                         "ACC paired with AEB as cars ship it: gains scaled to the platform, vSafe on")),
    ("fuzzy-ttc", Baseline("fuzzy_ttc", "FuzzyTTCController", "FuzzyTTCParams", "fuzzy_ttc",
                           "fuzzy TTC controller after Milanes et al.'s idea (our own design: the 2012 rule base "
                           "is unchecked)")),
)}
