"""The ego in SUMO: moved to exactly where the plant is, every 10 ms; the same seed gives
the same traffic; the lead is the in-lane vehicle ahead (ground truth); the yaw rate is the
path's curvature times the speed; the other drivers see the ego (no controller here: the
plant and its driver alone)."""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest

from hil_sim.scenario import ScenarioError
from hil_sim.simulation import Simulation
from hil_sim.traffic.simulation import TrafficWorld, traffic_simulation
from tests.traffic.harness import scenario_of
from tests.traffic.sumo_required import needs_sumo

pytestmark = needs_sumo


def _doc(**traffic: Any) -> dict[str, Any]:
    t: dict[str, Any] = {"network": "straight", "lanes": 3, "ego_lane": 1, "ego_start_m": 300.0}
    t.update(traffic)
    return {"name": "t", "duration_s": 6.0, "ego": {"speed_kph": 90}, "traffic": t}


def _drive(doc: dict[str, Any], seconds: float) -> tuple[Simulation, TrafficWorld, list[Any]]:
    sim = traffic_simulation(scenario_of(doc))
    world = sim.world
    assert isinstance(world, TrafficWorld)
    seen = []
    try:
        while sim.t_s < seconds - 1e-9:
            sim.advance()
            if sim.tick % 5 == 0:
                w = world.world
                seen.append((sim.tick, w.ego_distance_m - sim.ego.position_m, sim.gap_m))
    finally:
        world.close()
    return sim, world, seen


def test_the_ego_is_where_the_plant_is_and_the_same_seed_is_the_same_traffic() -> None:
    doc = _doc(flow_veh_per_h=3000.0, warmup_s=30.0, seed=7)
    sim_a, world_a, seen_a = _drive(doc, 4.0)
    offsets = [off for _k, off, _g in seen_a]
    # SUMO's ego moved as the plant, to SUMO's precision (it was 1e-6 m before SUMO's own
    # drivers decided every 0.1 s: a few micrometres of noise since, no drift)
    assert max(offsets) - min(offsets) < 1e-5
    assert world_a.truth.distance_m == pytest.approx(sim_a.ego.position_m, abs=0.3)
    sim_b, _w, seen_b = _drive(doc, 4.0)
    assert seen_a == seen_b and sim_a.trace.gap_m == sim_b.trace.gap_m
    doc["traffic"]["seed"] = 8
    _s, _w, seen_c = _drive(doc, 4.0)
    assert [g for *_x, g in seen_c] != [g for *_x, g in seen_a]


def test_the_lead_is_the_car_ahead_in_the_ego_lane_only() -> None:
    doc = _doc(
        vehicles_placed=[
            {"id": "beside", "lane_offset": 1, "gap_m": 10.0, "speed_kph": 90},
            {"id": "ahead", "lane_offset": 0, "gap_m": 40.0, "speed_kph": 90},
        ]
    )
    sim, world, _seen = _drive(doc, 1.0)
    assert sim.lead_visible and world.world.leader is not None
    assert world.world.leader.vehicle_id == "ahead"
    assert sim.gap_m == pytest.approx(40.0, abs=0.5)


@pytest.mark.parametrize("radius_m", [300.0, 1000.0])
def test_the_yaw_rate_is_the_path_curvature_times_the_speed(radius_m: float) -> None:
    doc = _doc(network="curve", radius_m=radius_m, lanes=2, ego_lane=0, ego_start_m=690.0)
    doc["ego"] = {"speed_kph": 72}
    sim, _w, _seen = _drive(doc, 4.0)  # 80 m into the curve, lane 0: the outer one
    expected = sim.ego.speed_mps / (radius_m + 3.5 / 2.0)
    assert sim.yaw_rate_radps == pytest.approx(expected, rel=0.08)
    assert sim.steering_angle_rad > 0.0  # turning left


def test_the_other_drivers_react_to_the_ego() -> None:
    doc = _doc(
        ego_lane=0,
        lanes=1,
        vehicles_placed=[{"id": "behind", "lane_offset": 0, "gap_m": -60.0, "speed_kph": 90}],
    )
    doc["ego"] = {"speed_kph": 90}
    doc["driver"] = {"brake_events": [[1.0, 6.0]]}  # the ego's driver brakes hard at 1 s
    doc["traffic"]["ego_driver"] = "cruise"
    sim = traffic_simulation(scenario_of(doc))
    world = sim.world
    assert isinstance(world, TrafficWorld)
    try:
        while sim.t_s < 4.0:
            sim.advance()
        follower_mps = world.world.speed_of("behind")
    finally:
        world.close()
    assert sim.ego.speed_mps < 20.0
    assert follower_mps < 22.0  # it slowed behind the ego


def test_a_bad_traffic_table_is_one_line() -> None:
    with pytest.raises(ScenarioError, match=r"^traffic\.events\[0\]\.kind: 'teleport' is not"):
        scenario_of(_doc(events=[{"kind": "teleport", "time_s": 1.0}]))
    with pytest.raises(ScenarioError, match=r"^traffic\.radius_m = 50\.0: must be in"):
        scenario_of(_doc(network="curve", radius_m=50.0))


def test_math_of_the_truth_ttc() -> None:
    from hil_sim.traffic.truth import ttc_constant_accel_s

    assert ttc_constant_accel_s(30.0, 10.0, 0.0) == pytest.approx(3.0)
    assert ttc_constant_accel_s(30.0, 0.0, 0.0) == math.inf
    # lead braking at 6 m/s^2 from equal speed: 30 = 3 t^2 -> t = sqrt(10)
    assert ttc_constant_accel_s(30.0, 0.0, 6.0) == pytest.approx(math.sqrt(10.0))


def test_injected_emergencies_are_seeded_spaced_and_in_their_ranges() -> None:
    from hil_sim.traffic.simulation import EMERGENCY_MARGIN_S, merged_events

    spec = scenario_of(_doc(emergency_every_s=300.0, seed=3)).traffic
    assert spec is not None
    events = merged_events(spec, 1800.0, 3)
    assert events == merged_events(spec, 1800.0, 3)  # seeded
    times = [e.time_s for e in events]
    assert times == sorted(times) and times[-1] < 1800.0 - EMERGENCY_MARGIN_S
    assert all(225.0 - 1e-6 <= b - a <= 375.0 + 1e-6 for a, b in itertools.pairwise(times))
    assert 4 <= len(events) <= 8 and all(e.distract for e in events)
    for e in events:
        if e.kind == "brake":
            assert 6.0 <= e.decel_mps2 <= 9.0 and e.vehicle == "lead" and e.within_m == 80.0
        else:
            assert e.kind == "cut_in" and 15.0 <= e.gap_m <= 30.0
            assert -40.0 / 3.6 <= e.rel_speed_mps <= -20.0 / 3.6
    other = scenario_of(_doc(emergency_every_s=300.0, seed=4)).traffic
    assert other is not None and merged_events(other, 1800.0, 3) != events


def test_the_truth_log_says_what_prompted_an_activation() -> None:
    from hil_sim.traffic.truth import TruthLog

    log = TruthLog()
    for k in range(300):  # 3 s at 10 ms: TTC 2.5 s from 1.0 s to 1.5 s, else 10 s
        t = k * 0.01
        log.record(t, 2.5 if 1.0 <= t < 1.5 else 10.0, t, 0.0, 30.0 * t)
    log.finish(3.0)
    assert log.danger == [(1.0, 1.5)]
    assert log.prompted(1.2) and log.prompted(2.4) and not log.prompted(2.6)
    assert log.lowest_ttc_s(2.0) == 2.5 and log.lowest_ttc_s(2.9) == 10.0
    assert log.where(2.0) == pytest.approx((2.0, 0.0), abs=0.011)


def test_aebs_own_braking_does_not_unprompt_its_full() -> None:
    """A lead braking at 8 m/s^2 50 m ahead at 25 m/s each; aebd brakes the ego at 6 m/s^2
    from 0.3 s: the true TTC stays above 3 s; the ego without aebd's braking (FreeEgo: the
    driver's 0 m/s^2 kept from 0.3 s) would have come under it, so what aebd does next is
    prompted."""
    from hil_sim.traffic.truth import FreeEgo, TruthLog, ttc_constant_accel_s

    log = TruthLog()
    x_e, v_e, x_l, v_l = 0.0, 25.0, 50.0, 25.0
    free: FreeEgo | None = None
    for k in range(200):
        t, active = k * 0.01, k >= 30
        a_e, a_l = (-6.0 if active else 0.0), -8.0
        if active and free is None:
            free = FreeEgo(t, x_e, v_e, 0.0)
        prompt = ttc = ttc_constant_accel_s(x_l - x_e, v_e - v_l, a_e - a_l)
        if free is not None:
            x_f, v_f, a_f = free.at(t)
            prompt = ttc_constant_accel_s(x_l - x_f, v_f - v_l, a_f - a_l)
        log.record(t, ttc, 0.0, 0.0, x_e, prompt)
        x_e, v_e = x_e + v_e * 0.01 + 0.5 * a_e * 1e-4, v_e + a_e * 0.01
        x_l, v_l = x_l + v_l * 0.01 + 0.5 * a_l * 1e-4, v_l + a_l * 0.01
    log.finish(2.0)
    assert log.min_ttc_s > 3.0  # the true motion, aebd's braking in it
    assert log.prompted(1.9)  # ... and without it
    plain = TruthLog()
    plain.record(1.9, log.min_ttc_s, 0.0, 0.0, 0.0)
    assert not plain.prompted(1.9)


def test_the_free_ego_keeps_the_drivers_acceleration_and_stops() -> None:
    from hil_sim.traffic.truth import FreeEgo

    free = FreeEgo(10.0, 100.0, 20.0, -2.0)
    assert free.at(11.0) == pytest.approx((119.0, 18.0, -2.0))
    assert free.at(30.0) == pytest.approx((200.0, 0.0, 0.0))  # stopped after 10 s, 100 m
    assert free.at(9.0) == pytest.approx((100.0, 20.0, -2.0))


def test_an_injected_lead_braking_waits_for_a_lead_settled_in_the_lane() -> None:
    """SUMO makes a car that starts changing into the ego's lane its leader at once, while
    it is still wholly in the next lane; an injected braking of "the lead" fired then was a
    cut-in and a hard braking in one (seed 1920825775 of traffic_highway_toyota at 1470.2 s:
    10.9 m ahead, 3.5 m to the left, 8.9 m/s^2, unavoidable). It waits for the car to have
    been the lead for SUMO's lane change (events.LEAD_SETTLED_S)."""
    from hil_sim.traffic.events import LEAD_SETTLED_S
    from hil_sim.traffic.radar import to_radar

    doc = _doc(
        vehicles_placed=[{"id": "adjacent", "lane_offset": 1, "gap_m": 12.0, "speed_kph": 90}],
        events=[
            {
                "kind": "brake",
                "vehicle": "lead",
                "time_s": 0.5,
                "decel_mps2": 8.0,
                "within_m": 80.0,
            },
            {
                "kind": "lane_change",
                "vehicle": "adjacent",
                "time_s": 1.0,
                "lane_offset": 0,
                "distract": False,
            },
        ],
    )
    sim = traffic_simulation(scenario_of(doc))
    world = sim.world
    assert isinstance(world, TrafficWorld)
    became_lead_s = math.inf
    lateral_m: dict[float, float] = {}  # the car's centre left of the ego's, per SUMO step
    try:
        while sim.t_s < 4.3 - 1e-9 and not sim.finished:
            sim.advance()
            w = world.world
            if sim.tick % world.every == 0:
                car = next(o for o in w.others_near() if o.vehicle_id == "adjacent")
                lateral_m[round(sim.t_s, 2)] = to_radar(w.ego_pose, car.pose.x_m, car.pose.y_m)[1]
            lead = w.leader
            if lead is not None and lead.vehicle_id == "adjacent":
                became_lead_s = min(became_lead_s, sim.t_s)
    finally:
        world.close()
    # SUMO's leader while the car is still half in the next lane (here at the lane change's
    # midpoint; a lane change SUMO's own driver decides on, at its start: the campaign's)
    assert 1.0 < became_lead_s < 2.5 and lateral_m[round(became_lead_s, 2)] > 1.0
    fired = [(t, v) for e, t, v in world.events.fired if e.kind == "brake"]
    assert len(fired) == 1 and fired[0][1] == "adjacent"
    assert fired[0][0] >= became_lead_s + LEAD_SETTLED_S - 0.02, fired
    assert abs(lateral_m[round(fired[0][0], 2)]) < 0.2  # braking in the lane, not entering it
