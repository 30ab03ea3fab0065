"""The project's import graph, read with `ast` from the sources (nothing is imported).

Every `import` and `from ... import` of a project module (`eeec...`, `sim_bench...`) is an edge,
module-level or inside a function (`in_function`), with its line and the comment on that line
or the line above it (the reason an in-function import must give).
"""
from __future__ import annotations

import ast
import dataclasses
import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]
ROOTS = {"eeec": REPO / "host" / "eeec", "sim_bench": REPO / "sim_bench"}


@dataclasses.dataclass(frozen=True)
class Edge:
    importer: str  # dotted module name
    imported: str  # dotted module name (the module, or the package when a name is taken from it)
    path: pathlib.Path
    line: int
    in_function: bool
    comment: str  # the comment on the import's line or on the line above it ("" if none)


def modules() -> dict[str, pathlib.Path]:
    """Dotted name -> source file of every project module."""
    found = {}
    for top, root in ROOTS.items():
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root).with_suffix("")
            parts = [top, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def _resolve(name: str, known: dict[str, pathlib.Path]) -> str | None:
    """The longest project module `name` starts with (a `from pkg import name` may name a function)."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in known:
            return cand
        parts.pop()
    return None


def _comment(lines: list[str], lineno: int) -> str:
    here = lines[lineno - 1]
    if "#" in here:
        return here.split("#", 1)[1].strip()
    if lineno >= 2 and lines[lineno - 2].strip().startswith("#"):
        return lines[lineno - 2].strip().lstrip("#").strip()
    return ""


def edges(known: dict[str, pathlib.Path] | None = None) -> list[Edge]:
    """The edges among `known` (dotted name -> source file; default: every project module)."""
    known = modules() if known is None else known
    out: list[Edge] = []
    for mod, path in known.items():
        src = path.read_text()
        lines = src.splitlines()
        tree = ast.parse(src, str(path))
        is_pkg = path.name == "__init__.py"
        package = mod if is_pkg else mod.rpartition(".")[0]

        def visit(node: ast.AST, in_function: bool) -> None:
            for child in ast.iter_child_nodes(node):
                inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
                targets: list[str] = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom):
                    if child.level:
                        base = package.split(".")
                        base = base[: len(base) - (child.level - 1)]
                        stem = ".".join(base + ([child.module] if child.module else []))
                    else:
                        stem = child.module or ""
                    targets = [f"{stem}.{a.name}" for a in child.names] if stem else []
                for t in targets:
                    if t.split(".")[0] not in ROOTS:
                        continue
                    r = _resolve(t, known)
                    if r is not None and r != mod:
                        out.append(Edge(mod, r, path, child.lineno, in_function, _comment(lines, child.lineno)))
                visit(child, inner)

        visit(tree, False)
    return out


def package_of(mod: str) -> str:
    """The package a module belongs to: `eeec.daemon.core` -> `eeec.daemon`; top-level modules are their own."""
    return mod
