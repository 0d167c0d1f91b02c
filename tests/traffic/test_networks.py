"""Networks generated from a description: netconvert builds each kind, the lanes follow the
described geometry (curve radius, S-bend, ring closed, oncoming lane), built once per key."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

from hil_sim.traffic.geometry import arc, polyline, straight
from hil_sim.traffic.networks import KINDS, NetworkError, NetworkSpec, build, layout
from tests.traffic.sumo_required import needs_sumo


@pytest.mark.parametrize("radius_m", [250.0, 1000.0])
def test_an_arc_is_points_on_its_circle(radius_m: float) -> None:
    pts = polyline([straight(100.0), arc(radius_m, 30.0)])
    assert pts[1] == pytest.approx((100.0, 0.0))
    centre = (100.0, radius_m)  # a left turn from heading east
    for p in pts[1:]:
        assert math.dist(p, centre) == pytest.approx(radius_m, abs=1e-6)
    assert max(math.dist(a, b) for a, b in itertools.pairwise(pts[1:])) <= 2.0 + 1e-9


def test_a_bad_description_is_one_line() -> None:
    with pytest.raises(NetworkError, match=r"^radius_m = 50.0: must be in \[100, 5000\]$"):
        NetworkSpec(kind="curve", radius_m=50.0)
    with pytest.raises(NetworkError, match=r"^kind: 'roundabout' is not one of straight"):
        NetworkSpec(kind="roundabout")


def test_rings_close_and_the_rural_road_has_an_oncoming_lane() -> None:
    oval = layout(NetworkSpec(kind="oval", radius_m=400.0, length_m=2000.0))
    assert oval.ring and oval.edges[-1].to_node == oval.edges[0].from_node
    assert oval.length_m == pytest.approx(2000.0 + 2.0 * math.pi * 400.0, rel=1e-3)
    rural = layout(NetworkSpec(kind="rural"))
    fwd, rev = rural.edges
    assert rev.shape == tuple(reversed(fwd.shape)) and rev.from_node == fwd.to_node


@needs_sumo
@pytest.mark.parametrize("kind", KINDS)
def test_netconvert_builds_every_kind_once(kind: str, tmp_path: Path) -> None:
    import sumolib

    spec = NetworkSpec(kind=kind, radius_m=300.0)
    path = build(spec, tmp_path)
    assert path.is_file() and path.parent.name == spec.key()
    stamp = path.stat().st_mtime_ns
    assert build(spec, tmp_path) == path and path.stat().st_mtime_ns == stamp  # cached
    net = sumolib.net.readNet(str(path))
    lay = layout(spec)
    for e in lay.edges:
        assert len(net.getEdge(e.edge_id).getLanes()) == e.lanes
    if kind == "curve":  # lane 0 lies a lane width right of the centre line: outside
        centre = (700.0, 300.0)
        for lane, offset_m in ((0, 3.5), (2, -3.5)):
            shape = net.getEdge("main").getLanes()[lane].getShape()
            on_arc = [
                p
                for p in shape
                if 0.05 < math.atan2(p[0] - centre[0], centre[1] - p[1]) < math.radians(40.0)
            ]
            assert len(on_arc) > 10
            for p in on_arc:
                assert math.dist(p, centre) == pytest.approx(300.0 + offset_m, abs=0.05)
