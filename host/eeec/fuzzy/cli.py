"""`eeec fis`: show the effective fuzzy model, evaluate one system.

    eeec fis show [--json] [--model PATH]
    eeec fis eval SYSTEM X1 X2 [--backend fast|skfuzzy] [--model PATH]

A bad model file or an unknown system prints one line on stderr and exits 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

from .backends import BACKENDS, make_engine
from .model import Model, ModelError, System, Variable, load_model

EXIT_USAGE = 2


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("fis", help="inspect and evaluate the fuzzy inference systems",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="fis_command", required=True)

    show = sub.add_parser("show", help="print the effective model (systems, variables, rules)")
    show.add_argument("--json", action="store_true", help="machine-readable JSON instead of tables")
    show.add_argument("--model", metavar="PATH", help="model file (default: the shipped eeec-table2)")
    show.set_defaults(func=cmd_show)

    ev = sub.add_parser("eval", help="crisp output of one system for two inputs")
    ev.add_argument("system", help="undesirability | likelihood | ig")
    ev.add_argument("x1", type=float, help="first input (ImpGoal, Distance or SenseOfReality)")
    ev.add_argument("x2", type=float, help="second input (AchGoal, Speed or Proximity)")
    ev.add_argument("--backend", choices=BACKENDS, default="fast", help="inference backend (default: fast)")
    ev.add_argument("--model", metavar="PATH", help="model file (default: the shipped eeec-table2)")
    ev.set_defaults(func=cmd_eval)
    return p


def _fail(message: str) -> int:
    print(f"eeec fis: {message}", file=sys.stderr)
    return EXIT_USAGE


def cmd_show(args: argparse.Namespace) -> int:
    try:
        model = load_model(args.model)
    except ModelError as exc:
        return _fail(str(exc))
    if args.json:
        print(json.dumps(model.to_dict(), indent=2))
    else:
        print(format_model(model))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    try:
        model = load_model(args.model)
        model.system(args.system)
        value = make_engine(model, args.backend).evaluate(args.system, args.x1, args.x2)
    except (ModelError, ValueError) as exc:
        return _fail(str(exc))
    print(f"{value:.6f}")
    return 0


# --------------------------------------------------------------------------- text layout

def _variable_lines(role: str, var: Variable) -> list[str]:
    lo, hi = var.universe
    lines = [f"  {role:<7}{var.name}  [{lo:g}, {hi:g}] unit {var.unit}, resolution {var.resolution:g}"]
    if var.description:
        lines.append(f"         {var.description}")
    for t in var.terms:
        lines.append(f"           {t.name:<10} a={t.a:<6g} b={t.b:<6g} c={t.c:g}")
    return lines


def _rule_matrix(system: System) -> list[str]:
    in1, in2 = system.inputs
    table = system.rule_table()
    w0 = max(len(in1.name), *(len(n) for n in in1.term_names))
    w = max(*(len(n) for n in in2.term_names), *(len(n) for n in system.output.term_names)) + 1
    corner = f"{in1.name} \\ {in2.name}"
    head = f"    {corner:<{max(w0, len(corner))}}"
    lines = [f"  rules ({system.output.name} for each {in1.name} row and {in2.name} column):",
             head + "".join(f"{n:>{w}}" for n in in2.term_names)]
    pad = len(head)
    for t1 in in1.term_names:
        lines.append(f"    {t1:<{pad - 4}}" + "".join(f"{table[(t1, t2)]:>{w}}" for t2 in in2.term_names))
    return lines


def format_model(model: Model) -> str:
    lines = [f"model {model.name} (format_version {model.format_version})"]
    if model.source:
        lines.append(f"  from {model.source}")
    if model.description:
        lines += [f"  {line}" for line in model.description.splitlines()]
    lines.append("  inference: Mamdani, AND = min, implication = min, aggregation = max, centroid")
    for name, s in model.systems.items():
        lines += ["", f"system {name}: {s.inputs[0].name}, {s.inputs[1].name} -> {s.output.name}"]
        if s.description:
            lines.append(f"  {s.description}")
        lines += _variable_lines("input", s.inputs[0]) + _variable_lines("input", s.inputs[1])
        lines += _variable_lines("output", s.output)
        lines += _rule_matrix(s)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry (`python -m eeec.fuzzy.cli show`), same as `eeec fis ...`."""
    parser = argparse.ArgumentParser(prog="eeec")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["fis", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
