"""Results of several partial mutmut runs as one py.json, function by function.

When the machine is too busy for the whole Python selection in one go, runs of parts of it
(`py --patterns`, or a run stopped early and collected) are merged here. mutmut numbers a
function's mutants in order, so a mutant's id names the same change only while its function is
unchanged. Per function:
- run now (at least half of its current mutants have a result in `runs`): the current mutants,
  each with its newest result; one not run now keeps the old result if the function is unchanged,
  else it is "not run";
- not run now, unchanged: the old results (same ids, same changes);
- not run now, changed since the old run: the old run's records of it (each names its own change
  in its diff), a re-run survivor replacing the old record of the same diff.
"""
from __future__ import annotations
from . import py_run


def function_of(mutant_id: str) -> str:
    return mutant_id.rsplit("__mutmut_", 1)[0]


def merge(old: list[dict], runs: list[list[dict]], current: list[dict], changed: set[str]
          ) -> tuple[list[dict], list[str]]:
    """(merged records, the changed functions whose records are the old run's)."""
    ran: dict[str, dict] = {}
    for recs in runs:          # oldest first: a later run wins
        for r in recs:
            if r["status"] != "not_checked":
                ran[r["id"]] = r
    cur_by_f: dict[str, list[dict]] = {}
    for r in current:
        cur_by_f.setdefault(function_of(r["id"]), []).append(r)
    old_by_id = {r["id"]: r for r in old}
    old_by_f: dict[str, list[dict]] = {}
    for r in old:
        old_by_f.setdefault(function_of(r["id"]), []).append(r)
    by_diff = {(function_of(i), r["diff"]): r for i, r in ran.items() if r.get("diff")}

    def mostly_ran(f: str) -> bool:
        cur = cur_by_f.get(f, [])
        return bool(cur) and 2 * sum(1 for r in cur if r["id"] in ran) >= len(cur)

    out: list[dict] = []
    kept_old_changed: list[str] = []
    for f in sorted(set(cur_by_f) | set(old_by_f)):
        if f not in cur_by_f and f not in changed:
            continue                        # gone from the code
        if f in old_by_f and f in changed and not mostly_ran(f):
            out.extend(by_diff.get((f, r.get("diff")), r) if r.get("diff") else r for r in old_by_f[f])
            kept_old_changed.append(f)
        elif f in old_by_f and not mostly_ran(f) and not any(r["id"] in ran for r in cur_by_f.get(f, [])):
            out.extend(old_by_f[f])
        else:
            for r in cur_by_f.get(f, []):
                if r["id"] in ran:
                    out.append(ran[r["id"]])
                elif f not in changed and r["id"] in old_by_id:
                    out.append(old_by_id[r["id"]])
                else:
                    out.append(r)
    return out, kept_old_changed


def changed_functions(old_source: str, new_source: str, module: str) -> set[str]:
    """mutmut's function names (eeec.daemon.MODULE.x_f, ...xǁClassǁmethod) whose source differs."""
    import ast

    def funcs(src: str) -> dict[str, str]:
        found = {}
        for n in ast.parse(src).body:
            if isinstance(n, ast.FunctionDef):
                found[f"eeec.daemon.{module}.x_{n.name}"] = ast.get_source_segment(src, n)
            elif isinstance(n, ast.ClassDef):
                for m in n.body:
                    if isinstance(m, ast.FunctionDef):
                        found[f"eeec.daemon.{module}.xǁ{n.name}ǁ{m.name}"] = ast.get_source_segment(src, m)
        return found

    old, new = funcs(old_source), funcs(new_source)
    return {k for k, v in new.items() if old.get(k) != v}


def changed_since(commit: str) -> set[str]:
    """The mutated daemon functions whose source differs between `commit` and this tree."""
    import subprocess

    out: set[str] = set()
    for f in py_run.files():
        rel = f"host/eeec/daemon/{f}.py"
        old = subprocess.run(["git", "-C", str(py_run.REPO), "show", f"{commit}:{rel}"],
                             capture_output=True, text=True)
        new = (py_run.REPO / rel).read_text()
        # a module the old commit did not have: all of it is new
        out |= changed_functions(old.stdout if old.returncode == 0 else "", new, f)
    return out
