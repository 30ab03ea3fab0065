"""Shipped fuzzy model files (TOML), loaded with `eeec.fuzzy.load_model`.

This is a package only so that setuptools ships the *.toml files as package data.
"""
