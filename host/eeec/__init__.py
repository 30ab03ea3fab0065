"""eeec: the EEEC_Agent fear-driven rear-end collision avoidance controller."""

__version__ = "0.1.0"
