"""eeec: the EEEC_Agent fear-driven rear-end collision avoidance controller."""

__version__ = "0.1.0"

import logging as _logging

# the library logs (eeec.daemon, eeec.ui) but never configures logging: `eeec run` does
_logging.getLogger("eeec").addHandler(_logging.NullHandler())
