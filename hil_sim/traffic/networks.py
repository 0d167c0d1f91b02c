"""SUMO networks generated from a small description (never hand-drawn XML, never committed).

A :class:`NetworkSpec` names a kind and a few numbers; :func:`layout` turns it into plain
nodes and edges (centre lines from :mod:`hil_sim.traffic.geometry`) and :func:`build`
runs SUMO's ``netconvert`` on them into a cache folder keyed by the description (and the
SUMO version), once. The kinds (docs/traffic.md has a figure of each):

- ``straight``: a multi-lane highway, ``length_m`` long.
- ``curve``: a straight, an arc of ``radius_m`` turning ``angle_deg`` (positive left), a
  straight: the curve's entrance is at ``ENTRY_M``.
- ``s_bend``: a straight, an arc left, the same arc right, a straight.
- ``on_ramp``: a two-lane highway with a one-lane ramp merging through an acceleration lane.
- ``rural``: a two-lane road, one lane each way (oncoming traffic), with two curves.
- ``oval``: a closed multi-lane highway (two straights, two half circles of ``radius_m``)
  that traffic drives round for hours: the campaign's network.
- ``rural_loop``: the same closed loop with one lane each way.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

from hil_sim.traffic.geometry import Piece, arc, length_m, polyline, straight

KINDS = ("straight", "curve", "s_bend", "on_ramp", "rural", "oval", "rural_loop")
#: where the curve (and the S-bend) begins, along the ego's road
ENTRY_M = 700.0
LANE_WIDTH_M = 3.5
#: part of a network's cache key: changed whenever netconvert's options change
BUILD_OPTIONS = "precision4"


class NetworkError(ValueError):
    """One line: why a network cannot be described or built."""


@dataclass(frozen=True, slots=True)
class NetworkSpec:
    kind: str = "straight"
    lanes: int = 3
    radius_m: float = 500.0
    angle_deg: float = 45.0
    length_m: float = 3000.0
    speed_limit_mps: float = 36.1  # 130 km/h

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise NetworkError(f"kind: {self.kind!r} is not one of {', '.join(KINDS)}")
        if not 1 <= self.lanes <= 5:
            raise NetworkError(f"lanes = {self.lanes!r}: must be in [1, 5]")
        if not 100.0 <= self.radius_m <= 5000.0:
            raise NetworkError(f"radius_m = {self.radius_m!r}: must be in [100, 5000]")
        if not 0.0 < abs(self.angle_deg) <= 120.0:
            raise NetworkError(f"angle_deg = {self.angle_deg!r}: must be in (0, 120] either way")
        if not 500.0 <= self.length_m <= 20000.0:
            raise NetworkError(f"length_m = {self.length_m!r}: must be in [500, 20000]")
        if not 5.0 <= self.speed_limit_mps <= 70.0:
            raise NetworkError(f"speed_limit_mps = {self.speed_limit_mps!r}: must be in [5, 70]")

    def key(self) -> str:
        text = json.dumps(asdict(self), sort_keys=True) + sumo_version() + BUILD_OPTIONS
        return f"{self.kind}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


@dataclass(frozen=True, slots=True)
class Edge:
    edge_id: str
    from_node: str
    to_node: str
    lanes: int
    shape: tuple[tuple[float, float], ...]


@dataclass(frozen=True, slots=True)
class Route:
    """Where traffic drives: the edges, the lanes it departs on, its share of the demand."""

    route_id: str
    edges: tuple[str, ...]
    lanes: tuple[int, ...]
    share: float = 1.0


@dataclass(frozen=True, slots=True)
class Layout:
    """A network as nodes, edges, explicit connections and routes; ``ring``: closed."""

    nodes: dict[str, tuple[float, float]]
    edges: tuple[Edge, ...]
    routes: tuple[Route, ...]
    ego_route: tuple[str, ...]
    ego_lanes: int  # lanes of the ego's road (the ego's lane index is below this)
    ring: bool = False
    length_m: float = 0.0  # of the ego's route (one lap of a ring)
    connections: tuple[tuple[str, int, str, int], ...] = field(default=())

    @property
    def two_way(self) -> bool:
        return any(e.edge_id.startswith("-") for e in self.edges)


def _chain(
    ids: list[str], pieces: list[list[Piece]], lanes: list[int], x0: float = 0.0
) -> tuple[dict[str, tuple[float, float]], list[Edge]]:
    """Consecutive edges along one centre line: node n0 -> n1 -> ... (closed when the last
    point comes back to the first)."""
    nodes: dict[str, tuple[float, float]] = {}
    edges: list[Edge] = []
    x, y, h = x0, 0.0, 0.0
    for i, (eid, ps, n) in enumerate(zip(ids, pieces, lanes, strict=True)):
        pts = polyline(ps, x, y, h)
        a, b = f"n{i}", f"n{i + 1}"
        nodes.setdefault(a, pts[0])
        nodes[b] = pts[-1]
        edges.append(Edge(eid, a, b, n, tuple(pts)))
        x, y = pts[-1]
        h += sum(math.radians(p.angle_deg) for p in ps if p.radius_m != 0.0)
    return nodes, edges


def _close(nodes: dict[str, tuple[float, float]], edges: list[Edge]) -> list[Edge]:
    """The last edge ends at the first node (a ring)."""
    last = edges[-1]
    first_node = edges[0].from_node
    del nodes[last.to_node]
    shape = (*last.shape[:-1], nodes[first_node])
    return [*edges[:-1], Edge(last.edge_id, last.from_node, first_node, last.lanes, shape)]


def _reverse(e: Edge, lanes: int = 1) -> Edge:
    return Edge(f"-{e.edge_id}", e.to_node, e.from_node, lanes, tuple(reversed(e.shape)))


def layout(spec: NetworkSpec) -> Layout:
    s = spec
    n = s.lanes
    all_lanes = tuple(range(n))
    if s.kind == "straight":
        nodes, edges = _chain(["main"], [[straight(s.length_m)]], [n])
    elif s.kind == "curve":
        pieces = [straight(ENTRY_M), arc(s.radius_m, s.angle_deg), straight(800.0)]
        nodes, edges = _chain(["main"], [pieces], [n])
    elif s.kind == "s_bend":
        pieces = [
            straight(ENTRY_M),
            arc(s.radius_m, s.angle_deg),
            arc(s.radius_m, -s.angle_deg),
            straight(800.0),
        ]
        nodes, edges = _chain(["main"], [pieces], [n])
    elif s.kind == "on_ramp":
        return _on_ramp(s)
    elif s.kind == "rural":
        pieces = [
            straight(ENTRY_M),
            arc(s.radius_m, s.angle_deg),
            straight(300.0),
            arc(s.radius_m, -s.angle_deg),
            straight(600.0),
        ]
        nodes, edges = _chain(["main"], [pieces], [1])
        edges.append(_reverse(edges[0]))
        fwd, rev = edges[0].edge_id, edges[1].edge_id
        routes = (Route("fwd", (fwd,), (0,), 0.5), Route("rev", (rev,), (0,), 0.5))
        return Layout(nodes, tuple(edges), routes, (fwd,), 1, False, length_m(pieces))
    else:  # oval, rural_loop
        side = [straight(s.length_m / 2.0), arc(s.radius_m, 180.0)]
        lanes = n if s.kind == "oval" else 1
        nodes, edges = _chain(["top", "bot"], [side, side], [lanes, lanes])
        edges = _close(nodes, edges)
        ring_len = 2.0 * length_m(side)
        ids = tuple(e.edge_id for e in edges)
        if s.kind == "oval":
            return Layout(
                nodes, tuple(edges), (Route("loop", ids, all_lanes),), ids, n, True, ring_len
            )
        edges += [_reverse(e) for e in reversed(edges)]
        back = tuple(e.edge_id for e in edges[2:])
        routes = (Route("loop", ids, (0,), 0.5), Route("back", back, (0,), 0.5))
        return Layout(nodes, tuple(edges), routes, ids, 1, True, ring_len)
    route = Route("main", ("main",), all_lanes)
    return Layout(nodes, tuple(edges), (route,), ("main",), n, False, edge_length_m(edges[0]))


def _on_ramp(s: NetworkSpec) -> Layout:
    """Two lanes of highway (m1, m3) with a third, the acceleration lane (lane 0 of m2),
    that the one-lane ramp (r) feeds and that ends where m3 begins."""
    n = max(2, s.lanes)
    nodes, edges = _chain(
        ["m1", "m2", "m3"],
        [[straight(ENTRY_M)], [straight(250.0)], [straight(1500.0)]],
        [n, n + 1, n],
    )
    m2 = edges[1]  # its extra lane on the right: the centre line half a lane to the right
    edges[1] = Edge(
        m2.edge_id,
        m2.from_node,
        m2.to_node,
        m2.lanes,
        tuple((x, y - LANE_WIDTH_M / 2.0) for x, y in m2.shape),
    )
    j = nodes["n1"]
    nodes["r0"] = (j[0] - 400.0, j[1] - 60.0)
    ramp_shape = tuple(
        (j[0] - 400.0 + 400.0 * f, j[1] - 60.0 * (1.0 - f) ** 2)
        for f in (i / 40 for i in range(41))
    )
    edges.append(Edge("ramp", "r0", "n1", 1, ramp_shape))
    conns = [("m1", i, "m2", i + 1) for i in range(n)]
    conns.append(("ramp", 0, "m2", 0))
    conns += [("m2", i + 1, "m3", i) for i in range(n)]
    routes = (
        Route("main", ("m1", "m2", "m3"), tuple(range(n)), 0.75),
        Route("merge", ("ramp", "m2", "m3"), (0,), 0.25),
    )
    return Layout(
        nodes,
        tuple(edges),
        routes,
        ("m1", "m2", "m3"),
        n,
        False,
        ENTRY_M + 250.0 + 1500.0,
        tuple(conns),
    )


def edge_length_m(e: Edge) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(e.shape))


# --- files and netconvert --------------------------------------------------------------------


def sumo_version() -> str:
    try:
        from importlib.metadata import version

        return version("eclipse-sumo")
    except Exception:
        return "unknown"


def sumo_binary(name: str) -> str:
    """A SUMO program (``netconvert``, ``sumo``) of the eclipse-sumo package, else PATH's."""
    try:
        import sumo

        path = Path(sumo.SUMO_HOME) / "bin" / name
        if path.is_file():
            return str(path)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        raise NetworkError(
            f"{name}: not found (install the traffic extra: pip install 'aebd[traffic]')"
        )
    return found


def _shape(points: tuple[tuple[float, float], ...]) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in points)


def _xml_files(lay: Layout, spec: NetworkSpec, folder: Path) -> list[str]:
    # a two-way road: each direction right of the shared centre line; else centred on it
    spread = "right" if lay.two_way else "center"
    nod = folder / "net.nod.xml"
    edg = folder / "net.edg.xml"
    nod.write_text(
        "<nodes>\n"
        + "".join(
            f'  <node id="{k}" x="{x:.3f}" y="{y:.3f}" type="priority"/>\n'
            for k, (x, y) in lay.nodes.items()
        )
        + "</nodes>\n",
        encoding="utf-8",
    )
    edg.write_text(
        "<edges>\n"
        + "".join(
            f'  <edge id="{e.edge_id}" from="{e.from_node}" to="{e.to_node}" '
            f'numLanes="{e.lanes}" speed="{spec.speed_limit_mps:.2f}" '
            f'width="{LANE_WIDTH_M}" spreadType="{spread}" shape="{_shape(e.shape)}"/>\n'
            for e in lay.edges
        )
        + "</edges>\n",
        encoding="utf-8",
    )
    args = ["--node-files", str(nod), "--edge-files", str(edg)]
    if lay.connections:
        con = folder / "net.con.xml"
        con.write_text(
            "<connections>\n"
            + "".join(
                f'  <connection from="{a}" fromLane="{i}" to="{b}" toLane="{j}"/>\n'
                for a, i, b, j in lay.connections
            )
            + "</connections>\n",
            encoding="utf-8",
        )
        args += ["--connection-files", str(con)]
    return args


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hil_sim" / "traffic"


def build(spec: NetworkSpec, out_dir: Path | None = None) -> Path:
    """The network file of ``spec`` (built by netconvert into ``out_dir``, by default the
    cache, unless it is there already); :class:`NetworkError` with one line on failure."""
    root = out_dir if out_dir is not None else cache_root()
    target = root / spec.key() / "net.net.xml"
    if target.is_file():
        return target
    root.mkdir(parents=True, exist_ok=True)
    lay = layout(spec)
    with tempfile.TemporaryDirectory(dir=root, prefix=".build-") as tmp:
        folder = Path(tmp)
        args = _xml_files(lay, spec, folder)
        cmd = [
            sumo_binary("netconvert"),
            *args,
            "--output-file",
            str(folder / "net.net.xml"),
            "--no-turnarounds",
            "true",
            "--offset.disable-normalization",
            "true",
            "--no-warnings",
            "true",
            # 0.1 mm, not 1 cm: the ego's yaw rate comes from its lane's curvature
            "--precision",
            "4",
        ]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        if res.returncode != 0 or not (folder / "net.net.xml").is_file():
            last = (res.stderr.strip().splitlines() or ["no output"])[-1]
            raise NetworkError(f"netconvert failed for {spec.kind}: {last}")
        final = root / spec.key()
        try:
            folder.rename(final)
        except OSError:  # built by another process meanwhile
            if not target.is_file():
                raise
        else:
            Path(tmp).mkdir()  # the context manager removes its (now empty) folder
    return target
