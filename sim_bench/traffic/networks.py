"""The SUMO networks the traffic scenarios ship (`networks/*.net.xml`), and how they were made.

    python -m sim_bench.traffic.networks      # rebuild them with SUMO's netconvert

Rings are two half-circle edges `top` and `bot` (lanes on the shape: spreadType center,
no turnarounds), so a route `top bot` repeated drives round and round; straight roads are
one edge `road`. The files are committed: a run needs no netconvert, and a user can pass a
network file of their own with the same edge names.
"""
from __future__ import annotations

import math
import os
import pathlib
import subprocess
import tempfile
from importlib import resources

__all__ = ["NETWORKS", "network_path", "build_all"]

# name -> (kind, length in m, lane speed limit in m/s)
NETWORKS = {
    "ring230": ("ring", 230.0, 30.0),          # Sugiyama et al. (2008): 230 m circuit
    # the paper's NetLogo torus, 51 patches of 100 ft, twice (edges top/bot and top2/bot2): NetLogo's
    # turtles pass through each other, so the bullet and the target each drive a ring of their own
    "ring_netlogo": ("ring2", 51 * 30.48, 50.0),
    "ring_big": ("ring", 60_000.0, 45.0),      # 1,000 vehicles at 60 m spacing (the batch benchmark)
    "ring_proto": ("ring", 46.0, 10.0),        # Sugiyama at the prototype's 1:5 scale (230 m x 0.2)
    "straight5k": ("straight", 5_000.0, 45.0),  # single-lane highway / platoon
    "straight1k": ("straight", 1_000.0, 10.0),  # the prototype's road
}


def network_path(name: str) -> pathlib.Path:
    return pathlib.Path(str(resources.files(__package__).joinpath("networks", f"{name}.net.xml")))


def _ring_edges(length: float, speed: float) -> tuple[str, str]:
    r = length / (2.0 * math.pi)
    segs = max(16, min(256, int(length / 2.0)))

    def arc(a0: float, a1: float) -> str:
        return " ".join(f"{r * math.cos(a0 + (a1 - a0) * k / segs):.4f},{r * math.sin(a0 + (a1 - a0) * k / segs):.4f}"
                        for k in range(segs + 1))
    nodes = f'<nodes><node id="A" x="{r:.4f}" y="0"/><node id="B" x="{-r:.4f}" y="0"/></nodes>'
    edges = (f'<edges><edge id="top" from="A" to="B" numLanes="1" speed="{speed:g}" spreadType="center" '
             f'shape="{arc(0.0, math.pi)}"/><edge id="bot" from="B" to="A" numLanes="1" speed="{speed:g}" '
             f'spreadType="center" shape="{arc(math.pi, 2.0 * math.pi)}"/></edges>')
    return nodes, edges


def _twin_ring_edges(length: float, speed: float) -> tuple[str, str]:
    nodes, edges = _ring_edges(length, speed)
    r = length / (2.0 * math.pi)
    shift = 2.0 * r + 100.0
    n2, e2 = _ring_edges(length, speed)
    import re
    n2 = re.sub(r'id="([AB])" x="([-0-9.]+)"', lambda m: f'id="{m.group(1)}2" x="{float(m.group(2)) + shift:.4f}"', n2)
    e2 = e2.replace('id="top"', 'id="top2"').replace('id="bot"', 'id="bot2"')
    e2 = e2.replace('from="A"', 'from="A2"').replace('to="B"', 'to="B2"').replace('from="B"', 'from="B2"').replace(
        'to="A"', 'to="A2"')
    e2 = re.sub(r'shape="([^"]*)"', lambda m: 'shape="' + " ".join(
        f"{float(p.split(',')[0]) + shift:.4f},{p.split(',')[1]}" for p in m.group(1).split()) + '"', e2)
    return (nodes.replace("</nodes>", "") + n2.replace("<nodes>", ""),
            edges.replace("</edges>", "") + e2.replace("<edges>", ""))


def _straight_edges(length: float, speed: float) -> tuple[str, str]:
    nodes = f'<nodes><node id="a" x="0" y="0"/><node id="b" x="{length:g}" y="0"/></nodes>'
    edges = f'<edges><edge id="road" from="a" to="b" numLanes="1" speed="{speed:g}"/></edges>'
    return nodes, edges


def build(name: str, out: pathlib.Path) -> None:
    from sumo import SUMO_HOME

    kind, length, speed = NETWORKS[name]
    nodes, edges = {"ring": _ring_edges, "ring2": _twin_ring_edges, "straight": _straight_edges}[kind](length, speed)
    with tempfile.TemporaryDirectory(prefix="eeec-net-") as tmp:
        n, e = pathlib.Path(tmp, "n.nod.xml"), pathlib.Path(tmp, "e.edg.xml")
        n.write_text(nodes)
        e.write_text(edges)
        subprocess.run([os.path.join(SUMO_HOME, "bin", "netconvert"), "--node-files", str(n), "--edge-files", str(e),
                        "-o", str(out), "--no-turnarounds", "true", "--no-warnings", "true",
                        "--output.street-names", "false"], check=True, capture_output=True)


def build_all(root: pathlib.Path | None = None) -> list[pathlib.Path]:
    root = root or pathlib.Path(__file__).with_name("networks")
    root.mkdir(exist_ok=True)
    out = []
    for name in NETWORKS:
        path = root / f"{name}.net.xml"
        build(name, path)
        out.append(path)
    return out


if __name__ == "__main__":
    for p in build_all():
        print(p)
