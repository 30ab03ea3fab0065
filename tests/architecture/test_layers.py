"""The layers (docs/architecture.md), checked on the import graph read from the sources.

    eeec (the product: the vehicle's host, the controllers)  <-  sim_bench plant  <-  rigs
    <-  studies  <-  CLIs

An arrow is "may be imported by". Each contract counts every import of a project module,
at module level and inside functions alike.
"""
from __future__ import annotations

import networkx as nx
import pytest

from . import import_graph as graph

EDGES = graph.edges()
MODULES = graph.modules()

# The plant: what the world is (physics, sensors, road users, scenarios as data).
PLANT = ("sim_bench.world", "sim_bench.vehicle", "sim_bench.sonar", "sim_bench.road_users", "sim_bench.scenario",
         "sim_bench.ncap", "sim_bench.traffic.networks", "sim_bench.traffic.profiles", "sim_bench.traffic.fleet",
         "sim_bench.traffic.scenarios", "sim_bench.traffic.datafiles", "sim_bench.traffic.sensing",
         "sim_bench.traffic.expression")
# The rigs: what runs a controller in the plant (boards, links, the bench, HIL, SUMO co-simulation).
RIGS = ("sim_bench.bench", "sim_bench.bench_options", "sim_bench.physics_loop", "sim_bench.emulated_rig",
        "sim_bench.daemon_process", "sim_bench.lockstep_daemon", "sim_bench.safety_watch", "sim_bench.fault_plan",
        "sim_bench.hil", "sim_bench.avr", "sim_bench.boards", "sim_bench.vlink", "sim_bench.fwlogic",
        "sim_bench.harness", "sim_bench.rig", "sim_bench.fault_kinds", "sim_bench.fault_models", "sim_bench.misconfig",
        "sim_bench.driven_blind", "sim_bench.summary", "sim_bench.oracles", "sim_bench.metrics",
        "sim_bench.traffic.cosim", "sim_bench.traffic.sumo_backend")
# The studies: campaigns over the rigs and the pages they write.
STUDIES = ("sim_bench.studies", "sim_bench.campaign", "sim_bench.traffic.suite", "sim_bench.traffic.report",
           "sim_bench.traffic.run_files",
           "sim_bench.traffic.type2")

# In-function imports of project modules: the most there may be, each for an optional dependency.
MAX_IN_FUNCTION = 20

# Left as they are, each for its reason (an entry here is a debt: remove it with the fix).
# eeec.fuzzy.engine.make_engine imports its two back-ends, which import engine.Engine: the
# factory belongs in a module of its own (the reference back-end's import stays lazy: skfuzzy).
KNOWN_CYCLES = [{"eeec.fuzzy.engine", "eeec.fuzzy.fast", "eeec.fuzzy.reference"}]
KNOWN_SILENT = {("eeec.fuzzy.engine", "eeec.fuzzy.fast"), ("eeec.fuzzy.engine", "eeec.fuzzy.reference"),
                ("eeec.amygdala.batch", "eeec.fuzzy")}


def _in(mod: str, prefixes: tuple[str, ...]) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in prefixes)


def is_cli(mod: str) -> bool:
    last = mod.rsplit(".", 1)[-1]
    return last in ("cli", "__main__") or last.endswith("_cli")


def _show(edges) -> str:
    return "\n".join(f"  {e.path.relative_to(graph.REPO)}:{e.line}: {e.importer} imports {e.imported}"
                     + (" (in a function)" if e.in_function else "") for e in edges)


def test_the_graph_is_read():
    # a reader that found nothing would pass every contract
    assert len(MODULES) > 100
    assert any(e.importer == "sim_bench.bench" and e.imported == "sim_bench.world" for e in EDGES)
    assert any(e.in_function for e in EDGES)


def _empty_package(mod: str) -> bool:
    return MODULES[mod].name == "__init__.py" and not any(e.importer == mod for e in EDGES)


def test_every_sim_bench_module_has_a_layer():
    # a new module must be placed (and so checked); CLIs and the mutation tooling stand apart
    apart = ("sim_bench.mutation", "sim_bench.gitrev", "sim_bench.commands")
    loose = [m for m in MODULES if m.startswith("sim_bench.") and not is_cli(m) and not _empty_package(m)
             and not _in(m, PLANT + RIGS + STUDIES + apart)]
    assert not loose, f"modules in no layer (add them to PLANT, RIGS or STUDIES): {loose}"


def test_the_product_never_imports_the_bench():
    bad = [e for e in EDGES if e.importer.startswith("eeec") and e.imported.startswith("sim_bench")]
    assert not bad, "eeec imports sim_bench:\n" + _show(bad)


@pytest.mark.parametrize("layer,name", [(PLANT, "the plant"), (RIGS, "the rigs")])
def test_plant_and_rigs_never_import_the_studies(layer, name):
    bad = [e for e in EDGES if _in(e.importer, layer) and _in(e.imported, STUDIES)]
    assert not bad, f"{name} import the studies:\n" + _show(bad)


def test_the_plant_never_imports_the_rigs():
    bad = [e for e in EDGES if _in(e.importer, PLANT) and _in(e.imported, RIGS)]
    assert not bad, "the plant imports the rigs:\n" + _show(bad)


def test_no_library_module_imports_a_cli_module():
    bad = [e for e in EDGES if not is_cli(e.importer) and is_cli(e.imported)]
    assert not bad, "library modules import CLI modules:\n" + _show(bad)


def test_no_module_cycles():
    g = nx.DiGraph((e.importer, e.imported) for e in EDGES)
    cycles = [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1 and c not in KNOWN_CYCLES]
    assert not cycles, f"modules importing each other (directly or round a loop): {cycles}"


def test_no_package_cycles():
    def package(mod: str) -> str:
        if is_cli(mod):
            return mod      # a CLI sits on top of the library: its own node
        if MODULES[mod].name == "__init__.py":
            return mod
        parent = mod.rpartition(".")[0]
        return mod if parent in graph.ROOTS else parent   # a top-level module is its own node

    known = set().union(*KNOWN_CYCLES)
    g = nx.DiGraph((package(e.importer), package(e.imported)) for e in EDGES
                   if package(e.importer) != package(e.imported) and not {e.importer, e.imported} <= known)
    cycles = [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]
    assert not cycles, f"packages importing each other: {cycles}"


def in_function_imports() -> list[graph.Edge]:
    """One per import statement inside a function (a statement naming several modules counts once)."""
    seen: dict[tuple, graph.Edge] = {}
    for e in EDGES:
        if e.in_function:
            seen.setdefault((e.path, e.line), e)
    return list(seen.values())


def test_in_function_imports_are_few_and_each_says_why():
    found = in_function_imports()
    silent = [e for e in found if not e.comment and (e.importer, e.imported) not in KNOWN_SILENT]
    assert not silent, "in-function project imports without a comment saying why:\n" + _show(silent)
    assert len(found) <= MAX_IN_FUNCTION, (f"{len(found)} in-function project imports (at most {MAX_IN_FUNCTION}, "
                                           "for optional dependencies):\n" + _show(found))


# What a CLI module may not do itself (issue 24 part 5: a CLI only parses, calls and prints): run
# programs, patch or write files, build CSV or gzip files. Library functions do it.
_CLI_FORBIDDEN_IMPORTS = {"subprocess", "shutil", "csv", "gzip"}
_CLI_FORBIDDEN_CALLS = {"write_text", "write_bytes", "sub", "subn", "savefig", "savez", "savez_compressed"}


def test_a_cli_only_parses_calls_and_prints():
    import ast

    bad, seen = [], 0
    for mod, path in sorted(MODULES.items()):
        if not is_cli(mod):
            continue
        seen += 1
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name.split(".")[0] for a in node.names] if isinstance(node, ast.Import)
                     else [node.module.split(".")[0]] if isinstance(node, ast.ImportFrom) and node.module and not node.level
                     else [])
            bad += [f"{mod}:{node.lineno}: imports {n}" for n in names if n in _CLI_FORBIDDEN_IMPORTS]
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in _CLI_FORBIDDEN_CALLS):
                bad.append(f"{mod}:{node.lineno}: calls .{node.func.attr}()")
    assert seen >= 15 and not bad, "\n".join(bad)
