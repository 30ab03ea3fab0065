"""The commands' number options are parsed in one place (eeec.argtypes): a bad number names
the flag, the value and the range, whichever command it was given to."""
from __future__ import annotations

import argparse

import pytest

from eeec import agent_cli
from eeec.argtypes import number, whole_number
from sim_bench import cli as bench_cli
from sim_bench.campaign.options import jobs_type
from sim_bench.traffic import cli as traffic_cli


@pytest.mark.parametrize("parse, text, message", [
    (number("--lag", 0.0), "-0.1", "--lag -0.1: must be >= 0"),
    (number("--hz", 0.0, lo_open=True), "0", "--hz 0: must be > 0"),
    (number("--hz", 0.0, lo_open=True), "inf", "--hz inf: must be > 0"),
    (number("--hz", 0.0, lo_open=True), "nan", "--hz nan: must be > 0"),
    (number("--loss", 0.0, 1.0), "1.5", "--loss 1.5: must be in [0, 1]"),
    (number("--loss", 0.0, 1.0), "lots", "--loss 'lots': must be a number in [0, 1]"),
    (whole_number("--seed", 0), "1.5", "--seed '1.5': must be a whole number >= 0"),
    (jobs_type(), "0", "--jobs 0: must be >= 1 (the worker processes)"),
])
def test_a_bad_number_names_the_flag_the_value_and_the_range(parse, text, message):
    with pytest.raises(argparse.ArgumentTypeError) as err:
        parse(text)
    assert str(err.value) == message


def test_the_bounds_themselves_are_taken_or_refused_as_stated():
    assert number("--lag", 0.0)("0") == 0.0
    assert number("--loss", 0.0, 1.0)("1") == 1.0
    assert whole_number("--seed", 0)("0") == 0


def _parser(add):
    p = argparse.ArgumentParser(prog="eeec")
    sub = p.add_subparsers()
    add(sub)
    return p


@pytest.mark.parametrize("add, argv, message", [
    (agent_cli.add_parser, ["approach", "--hz", "-3"], "--hz -3: must be > 0"),
    (agent_cli.add_parser, ["approach", "--lag", "x"], "--lag 'x': must be a number >= 0"),
    (bench_cli.add_parser, ["bench", "--duration", "0"], "--duration 0: must be > 0"),
    (bench_cli.add_parser, ["bench", "--jobs", "0"], "--jobs 0: must be >= 1 (the worker processes)"),
    (traffic_cli.add_parser, ["sumo", "--v2v-loss", "2"], "--v2v-loss 2: must be in [0, 1]"),
])
def test_the_commands_use_them(add, argv, message, capsys):
    with pytest.raises(SystemExit):
        _parser(add).parse_args(argv)
    assert message in capsys.readouterr().err
