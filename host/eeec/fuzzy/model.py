"""The fuzzy model as data: dataclasses, the TOML loader and its validation.

A model file holds three two-input Mamdani systems (undesirability, likelihood,
ig). Everything both backends need comes from here, so the file is the single
source of truth for terms and rules. Bad files are refused with a `ModelError`
that names the system, the variable or rule, and the offending value.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from eeec import tomlfile

FORMAT_VERSION = 1
# Systems every model must define, in evaluation order, with the paper's input names.
SYSTEM_NAMES: tuple[str, ...] = ("undesirability", "likelihood", "ig")
DEFAULT_MODEL = "eeec-table2"
MAX_SAMPLES = 100_001  # guards the reference backend against absurd resolutions


class ModelError(ValueError):
    """A model file that cannot be used; the message says where and why."""


@dataclass(frozen=True)
class Term:
    """A triangular membership function: feet `a`, `c`, peak `b` (a <= b <= c, a < c)."""

    name: str
    a: float
    b: float
    c: float

    def membership(self, x: float) -> float:
        """Triangle membership at `x` (a vertical side gives 1 at the peak)."""
        a, b, c = self.a, self.b, self.c
        if x <= a or x >= c:
            return 1.0 if x == b else 0.0
        if x < b:
            return (x - a) / (b - a)
        if x > b:
            return (c - x) / (c - b)
        return 1.0

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "points": [self.a, self.b, self.c]}


@dataclass(frozen=True)
class Variable:
    name: str
    unit: str
    universe: tuple[float, float]
    resolution: float
    terms: tuple[Term, ...]
    description: str = ""

    @property
    def lo(self) -> float:
        return self.universe[0]

    @property
    def hi(self) -> float:
        return self.universe[1]

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    @property
    def samples(self) -> int:
        """Number of points the reference backend samples the universe with."""
        return int(round((self.hi - self.lo) / self.resolution)) + 1

    def term(self, name: str) -> Term:
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "unit": self.unit,
            "universe": list(self.universe),
            "resolution": self.resolution,
            "terms": [t.to_dict() for t in self.terms],
        }


@dataclass(frozen=True)
class Rule:
    """IF input1 is `if1` AND input2 is `if2` THEN output is `then`."""

    if1: str
    if2: str
    then: str

    def to_list(self) -> list[str]:
        return [self.if1, self.if2, self.then]


@dataclass(frozen=True)
class System:
    name: str
    inputs: tuple[Variable, Variable]
    output: Variable
    rules: tuple[Rule, ...]
    description: str = ""

    def rule_table(self) -> dict[tuple[str, str], str]:
        """(input1 term, input2 term) -> output term."""
        return {(r.if1, r.if2): r.then for r in self.rules}

    def to_dict(self) -> dict[str, Any]:
        return {
            "description": self.description,
            "inputs": [v.to_dict() for v in self.inputs],
            "output": self.output.to_dict(),
            "rules": [r.to_list() for r in self.rules],
        }


@dataclass(frozen=True)
class Model:
    format_version: int
    name: str
    description: str
    systems: Mapping[str, System]
    source: str | None = None  # where it was loaded from, for messages

    def system(self, name: str) -> System:
        try:
            return self.systems[name]
        except KeyError:
            raise ModelError(
                f"unknown system {name!r} (known: {', '.join(self.systems)})") from None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict with the same layout as the TOML file."""
        return {
            "format_version": self.format_version,
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "systems": {n: s.to_dict() for n, s in self.systems.items()},
        }


# --------------------------------------------------------------------------- loading

def model_path(name: str = DEFAULT_MODEL) -> Path:
    """Path of a shipped model file by name (e.g. "eeec-table2", "paper-table1")."""
    return Path(str(tomlfile.resolve(name, resources.files("eeec.fuzzy.models"), "model", ModelError)))


def shipped_models() -> list[str]:
    return tomlfile.shipped_names(resources.files("eeec.fuzzy.models"))


def load_model(path: str | Path | None = None, system_names: tuple[str, ...] | None = None) -> Model:
    """Load and validate a model file; None = the shipped Table-2-consistent default.
    `system_names`: the systems the file must hold (default: EEEC's three)."""
    path = model_path() if path is None else Path(path)
    data = tomlfile.read_toml(path, f"model file {path}", ModelError)
    return parse_model(data, source=str(path), system_names=system_names)


def parse_model(data: Mapping[str, Any], source: str | None = None,
                system_names: tuple[str, ...] | None = None) -> Model:
    """Validate an already-parsed model (e.g. from TOML or `Model.to_dict()`)."""
    where = f"{source}: " if source else ""
    try:
        return _parse_model(data, source, system_names or SYSTEM_NAMES)
    except ModelError as exc:
        raise ModelError(where + str(exc)) from None


def _keys(table: Mapping[str, Any], where: str, required: set[str], optional: set[str]) -> None:
    if not isinstance(table, Mapping):
        raise ModelError(f"{where}: expected a table, got {table!r}")
    unknown = sorted(set(table) - required - optional)
    if unknown:
        raise ModelError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(required | optional))})")
    missing = sorted(required - set(table))
    if missing:
        raise ModelError(f"{where}: missing key {missing[0]!r}")


def _string(value: Any, where: str) -> str:
    return tomlfile.value(value, str, where, ModelError)


def _number(value: Any, where: str) -> float:
    return tomlfile.value(value, float, where, ModelError)


def _parse_model(data: Mapping[str, Any], source: str | None, names: tuple[str, ...] = SYSTEM_NAMES) -> Model:
    _keys(data, "model", {"format_version", "name", "systems"}, {"description", "source"})
    version = data["format_version"]
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise ModelError(f"format_version = {version!r} is not supported (this eeec reads {FORMAT_VERSION})")
    name = _string(data["name"], "name")
    description = _string(data.get("description", ""), "description").strip()
    systems_raw = data["systems"]
    if not isinstance(systems_raw, Mapping):
        raise ModelError(f"systems: expected a table, got {systems_raw!r}")
    for sname in systems_raw:
        if sname not in names:
            raise ModelError(f"unknown system {sname!r} (expected: {', '.join(names)})")
    for sname in names:
        if sname not in systems_raw:
            raise ModelError(f"missing system {sname!r} (expected: {', '.join(names)})")
    systems = {s: _parse_system(s, systems_raw[s]) for s in names}
    return Model(FORMAT_VERSION, name, description, systems, source)


def _parse_system(sname: str, raw: Mapping[str, Any]) -> System:
    where = f"system {sname!r}"
    _keys(raw, where, {"inputs", "output", "rules"}, {"description"})
    inputs_raw = raw["inputs"]
    if not isinstance(inputs_raw, list) or len(inputs_raw) != 2:
        raise ModelError(f"{where}: 'inputs' must list exactly two variables, got "
                         f"{len(inputs_raw) if isinstance(inputs_raw, list) else repr(inputs_raw)}")
    inputs = tuple(_parse_variable(f"{where}, input {i + 1}", v) for i, v in enumerate(inputs_raw))
    output = _parse_variable(f"{where}, output", raw["output"])
    names = [v.name for v in (*inputs, output)]
    if len(set(names)) != 3:
        raise ModelError(f"{where}: variable names must differ, got {names}")
    rules = _parse_rules(where, raw["rules"], inputs, output)  # type: ignore[arg-type]
    return System(sname, inputs, output, rules,  # type: ignore[arg-type]
                  _string(raw.get("description", ""), f"{where}: description"))


def _parse_variable(where: str, raw: Mapping[str, Any]) -> Variable:
    if isinstance(raw, Mapping) and isinstance(raw.get("name"), str) and raw["name"]:
        where = f"{where} {raw['name']!r}"  # name the variable even when other keys are wrong
    _keys(raw, where, {"name", "universe", "resolution", "terms"}, {"unit", "description"})
    name = _string(raw["name"], f"{where}: name")
    if not name:
        raise ModelError(f"{where}: empty variable name")
    uni = raw["universe"]
    if not isinstance(uni, list) or len(uni) != 2:
        raise ModelError(f"{where}: universe must be [lo, hi], got {uni!r}")
    lo, hi = (_number(u, f"{where}: universe") for u in uni)
    if not lo < hi:
        raise ModelError(f"{where}: universe [{lo}, {hi}] is empty (need lo < hi)")
    res = _number(raw["resolution"], f"{where}: resolution")
    steps = (hi - lo) / res if res > 0 else 0.0
    if res <= 0 or steps < 2:
        raise ModelError(f"{where}: resolution {res} must be > 0 and at most half the universe width")
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise ModelError(f"{where}: resolution {res} does not divide the universe [{lo}, {hi}] "
                         f"into whole steps ({steps:g})")
    if round(steps) + 1 > MAX_SAMPLES:
        raise ModelError(f"{where}: resolution {res} gives {round(steps) + 1} samples (max {MAX_SAMPLES})")
    terms = _parse_terms(where, raw["terms"], lo, hi)
    return Variable(name, _string(raw.get("unit", "1"), f"{where}: unit"), (lo, hi), res, terms,
                    _string(raw.get("description", ""), f"{where}: description"))


def _parse_terms(where: str, raw: Any, lo: float, hi: float) -> tuple[Term, ...]:
    if not isinstance(raw, list) or len(raw) < 2:
        raise ModelError(f"{where}: 'terms' must list at least two terms, got {raw!r}")
    terms: list[Term] = []
    for i, t in enumerate(raw):
        tw = f"{where}, term {i + 1}"
        _keys(t, tw, {"name", "points"}, set())
        tname = _string(t["name"], f"{tw}: name")
        if not tname:
            raise ModelError(f"{tw}: empty term name")
        tw = f"{where}, term {tname!r}"
        if any(tname == o.name for o in terms):
            raise ModelError(f"{tw}: duplicate term name")
        pts = t["points"]
        if not isinstance(pts, list) or len(pts) != 3:
            raise ModelError(f"{tw}: points must be [a, b, c] (feet a, c and peak b), got {pts!r}")
        a, b, c = (_number(p, f"{tw}: points") for p in pts)
        if a > b or b > c or a == c:
            raise ModelError(f"{tw}: triangle points [{a}, {b}, {c}] must satisfy a <= b <= c and a < c")
        # Feet may stick out (shoulder terms); the peak must be reachable by inputs.
        if not lo <= b <= hi:
            raise ModelError(f"{tw}: peak {b} lies outside the universe [{lo}, {hi}]")
        # A vertical side inside the universe is a jump that the sampled reference backend
        # turns into a one-resolution-step ramp: the two backends could not agree there.
        if (a == b and lo < b) or (b == c and b < hi):
            raise ModelError(f"{tw}: triangle points [{a}, {b}, {c}] have a vertical side at {b} inside "
                             f"the universe [{lo}, {hi}] (a == b or b == c only at a universe end)")
        if terms and b <= terms[-1].b:
            raise ModelError(f"{tw}: peak {b} is not above the previous term's peak {terms[-1].b} "
                             f"(list terms in universe order)")
        terms.append(Term(tname, a, b, c))
    # Every point of the universe must belong to some term, else no rule can fire there.
    for left, right in zip(terms, terms[1:]):
        if right.a >= left.c:
            raise ModelError(f"{where}: gap between terms {left.name!r} (ends at {left.c}) and "
                             f"{right.name!r} (starts at {right.a}): inputs there match no term")
    for x in (lo, hi):
        if max(t.membership(x) for t in terms) <= 0.0:
            raise ModelError(f"{where}: universe end {x} belongs to no term")
    return tuple(terms)


def _parse_rules(where: str, raw: Any, inputs: tuple[Variable, ...], output: Variable) -> tuple[Rule, ...]:
    if not isinstance(raw, list):
        raise ModelError(f"{where}: 'rules' must be a list of [term, term, term], got {raw!r}")
    variables = (*inputs, output)
    seen: dict[tuple[str, str], int] = {}
    rules: list[Rule] = []
    for i, r in enumerate(raw, start=1):
        rw = f"{where}, rule {i} {r!r}"
        if not isinstance(r, list) or len(r) != 3 or not all(isinstance(x, str) for x in r):
            raise ModelError(f"{rw}: a rule is [{inputs[0].name} term, {inputs[1].name} term, "
                             f"{output.name} term]")
        for value, var in zip(r, variables):
            if value not in var.term_names:
                raise ModelError(f"{rw}: unknown term {value!r} for variable {var.name!r} "
                                 f"(known: {', '.join(var.term_names)})")
        key = (r[0], r[1])
        if key in seen:
            raise ModelError(f"{rw}: duplicate rule for ({r[0]}, {r[1]}), already given by rule {seen[key]}")
        seen[key] = i
        rules.append(Rule(*r))
    missing = [(t1, t2) for t1 in inputs[0].term_names for t2 in inputs[1].term_names if (t1, t2) not in seen]
    if missing:
        total = len(inputs[0].terms) * len(inputs[1].terms)
        shown = ", ".join(f"({a}, {b})" for a, b in missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise ModelError(f"{where}: missing rule for {shown}: {len(rules)} of {total} combinations "
                         f"of {inputs[0].name} x {inputs[1].name} given")
    return tuple(rules)
