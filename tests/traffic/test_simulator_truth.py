"""Three things of the simulator the injected cut-ins showed (docs/traffic.md, "The
simulator's cut-ins"): the cut-in is placed at its drawn gap along the ego's lane on a
curve, the track radar sees a car whose near corner is in its field of view, and the ICD's
ground-truth lead is a car whose footprint overlaps the ego's lane before SUMO moves it
into the lane."""

from __future__ import annotations

import math
from typing import Any

import pytest

from hil_sim.sensors.tracks import TrackRadarParams
from hil_sim.traffic.geometry import LaneFrame, arc, polyline, straight
from hil_sim.traffic.radar import TrafficTrackRadar, to_radar
from hil_sim.traffic.simulation import TrafficWorld, traffic_simulation
from hil_sim.traffic.world import Other, Pose
from tests.traffic.harness import scenario_of
from tests.traffic.sumo_required import needs_sumo

OVAL = {"network": "oval", "lanes": 3, "radius_m": 750, "length_m": 4000}


def test_a_lane_frame_gives_stations_and_offsets_along_a_curve() -> None:
    r = 750.0
    frame = LaneFrame(polyline([straight(100.0), arc(r, 90.0)]))
    # a point 3.5 m inside the arc, 0.1 rad into it: 100 + 75 m along, 3.5 m left
    a = 0.1
    x, y = 100.0 + (r - 3.5) * math.sin(a), r - (r - 3.5) * math.cos(a)
    s, lat = frame.locate(x, y, 170.0, 20.0)
    assert s == pytest.approx(100.0 + r * a, abs=0.01) and lat == pytest.approx(3.5, abs=0.01)
    px, py, h = frame.point_at(100.0 + r * a)
    assert math.hypot(px - 100.0 - r * math.sin(a), py - r + r * math.cos(a)) < 0.01
    assert h == pytest.approx(a, abs=0.003)


def _cut_in_doc(lane_offset: int, ego_start_m: float) -> dict[str, Any]:
    traffic = dict(OVAL, ego_lane=1, ego_start_m=ego_start_m, ego_driver="cruise")
    traffic["events"] = [
        {
            "kind": "cut_in",
            "time_s": 0.5,
            "gap_m": 15.0,
            "rel_speed_kph": 0.0,
            "lane_offset": lane_offset,
        }
    ]
    return {"name": "t", "duration_s": 3.0, "ego": {"speed_kph": 90}, "traffic": traffic}


@needs_sumo
@pytest.mark.parametrize(("lane_offset", "ego_start_m"), [(1, 2300.0), (-1, 2300.0), (1, 800.0)])
def test_a_cut_in_is_placed_at_its_drawn_gap_on_a_curve(
    lane_offset: int, ego_start_m: float
) -> None:
    """SUMO gives every lane of an edge the edge's length and scales each lane's shape to
    it, so the same lane position is not abreast in two lanes, and the difference grows
    along the edge (on the straight too): for 15 m drawn the old injector put the car 10.3 m
    ahead in the inner lane 2,300 m along the edge (in the half circle), 19.2 m in the
    outer one, and 12.7 m at 800 m. Its rear bumper is now abreast of the ego lane's point
    gap_m ahead: 15 m along the lane, in the ego's frame 15 m less the chord's 0.07 m."""
    sim = traffic_simulation(scenario_of(_cut_in_doc(lane_offset, ego_start_m)))
    world = sim.world
    assert isinstance(world, TrafficWorld)
    try:
        while not any(o.vehicle_id == "cut_in1" for o in world.world.others_near()):
            sim.advance()
            assert sim.t_s < 1.0
        w = world.world
        car = next(o for o in w.others_near() if o.vehicle_id == "cut_in1")
        rx = car.pose.x_m - car.length_m * math.cos(car.pose.heading_rad)
        ry = car.pose.y_m - car.length_m * math.sin(car.pose.heading_rad)
        long_m, lat_m = to_radar(w.ego_pose, rx, ry)
        along_m, off_m = w.along_ego_lane(rx, ry)
    finally:
        world.close()
    assert long_m == pytest.approx(15.0, abs=0.5)
    assert along_m == pytest.approx(15.0, abs=0.1)
    assert abs(lat_m) == pytest.approx(3.5, abs=0.3) and off_m * lane_offset > 3.3


def _radar_sees(long_m: float, lat_m: float, rel_heading_rad: float = 0.0) -> bool:
    """Is a car whose rear bumper's centre is at (long, lat) from the ego's front bumper
    (ego at the origin heading east) in the track radar's objects?"""
    ego = Pose(0.0, 0.0, 0.0)
    h = rel_heading_rad
    car = Other(
        "car", Pose(long_m + 4.6 * math.cos(h), lat_m + 4.6 * math.sin(h), h), 20.0, 4.6, 1.8
    )
    radar = TrafficTrackRadar(
        TrackRadarParams(), 0.002, lambda: (ego, 25.0, 0.0, [car], []), posts=[]
    )
    return any(obj.key == "car" for obj in radar.objects())


def test_the_track_radar_sees_a_car_whose_near_corner_is_in_view() -> None:
    """Seed 643172102's cut-in, 5.2 m ahead and 2.58 m over, was lost at 25.6 degrees (its
    face's centre) while its near corner (1.68 m over, 18 degrees) was in view; the field of
    view is now tested on the facing bumper's point nearest the boresight, the report stays
    at the face's centre."""
    assert _radar_sees(5.2, 2.58)  # the corner at 1.68 m: in the 25 degrees
    assert _radar_sees(6.0, -3.3)  # right: the corner at 2.4 m (21.8 degrees)
    assert _radar_sees(5.2, 2.58, rel_heading_rad=-0.1)  # moving in: its face turned
    assert not _radar_sees(5.2, 3.5)  # the corner at 2.6 m: 26.6 degrees, out
    assert not _radar_sees(3.0, 2.5)  # the corner at 1.6 m: 28 degrees, out
    assert _radar_sees(40.0, 0.3)  # dead ahead as before


@needs_sumo
def test_a_cut_in_is_the_icd_lead_once_its_footprint_overlaps_the_ego_lane() -> None:
    """SUMO makes a car that TraCI moves into the ego's lane its leader only at the lane
    change's midpoint (its centre 1.75 m over; for seed 643172102 of traffic_highway 0.35 s
    before the impact). The ICD's ground truth is the nearest car ahead whose footprint
    overlaps the ego's lane: its near side inside the lane's half width (its centre within
    1.75 + 0.9 m), earlier."""
    doc = {
        "name": "t",
        "duration_s": 4.0,
        "ego": {"speed_kph": 90},
        "traffic": {
            "network": "straight",
            "lanes": 3,
            "ego_lane": 1,
            "ego_start_m": 300.0,
            "ego_driver": "cruise",
            "vehicles_placed": [
                {"id": "adjacent", "lane_offset": 1, "gap_m": 12.0, "speed_kph": 90}
            ],
            "events": [
                {
                    "kind": "lane_change",
                    "vehicle": "adjacent",
                    "time_s": 1.0,
                    "lane_offset": 0,
                    "distract": False,
                }
            ],
        },
    }
    sim = traffic_simulation(scenario_of(doc))
    world = sim.world
    assert isinstance(world, TrafficWorld)
    rows: list[tuple[float, float, bool, float, bool]] = []  # t, lateral, ICD lead, gap, SUMO's
    try:
        while sim.t_s < 3.5 - 1e-9:
            sim.advance()
            if sim.tick % world.every:
                continue
            w = world.world
            car = next(o for o in w.others_near() if o.vehicle_id == "adjacent")
            lat = to_radar(w.ego_pose, car.pose.x_m, car.pose.y_m)[1]
            sumo = w.leader is not None and w.leader.vehicle_id == "adjacent"
            rows.append((sim.t_s, lat, sim.lead_visible, sim.gap_m, sumo))
    finally:
        world.close()
    sumo_s = min(t for t, *_x, sumo in rows if sumo)
    icd = [(t, lat, gap) for t, lat, seen, gap, _s in rows if seen]
    assert icd, "never the ICD's lead"
    t0, lat0, gap0 = icd[0]
    assert 2.6 <= lat0 <= 2.7  # from the moment its side crosses into the ego's lane
    assert t0 < sumo_s - 0.3
    assert gap0 == pytest.approx(12.0, abs=0.3)
    assert all(seen for t, _l, seen, _g, _s in rows if t >= t0)  # and stays
    assert not any(seen for _t, lat, seen, _g, _s in rows if lat > 2.75)
