"""A :class:`~hil_sim.simulation.Simulation` whose lead and road come from SUMO traffic.

:func:`traffic_simulation` builds the simulation of a scenario with a ``[traffic]`` table
and attaches :class:`TrafficWorld` as its world: the plant (tyres, hydraulics, ABS, pitch)
is hil_sim's as always, aebd brakes it; every ``step_s / 2 ms`` ticks (10 ms: 5 ticks, in
lockstep with the bus clock) SUMO is stepped with the ego moved to where the plant is. In
between, the lead is carried on at its speed and acceleration. What the sensors get:

- the ICD radar and a one-lead profile: the lead along the ego's lane (ground truth);
- a track radar (Toyota TRACK_A/B): :class:`~hil_sim.traffic.radar.TrafficTrackRadar`;
- yaw rate and steering angle from the ego's path: its lane's curvature where it is
  (:meth:`~hil_sim.traffic.world.World` reads it from SUMO's lane geometry) times its
  speed, and the road-wheel angle of that curvature times the steering ratio
  (``atan(L kappa) * STEER_RATIO``).
"""

from __future__ import annotations

import itertools
import math
import random
from dataclasses import replace
from pathlib import Path

from aebd.codec import AebDatabase
from hil_sim.models import driver
from hil_sim.models.lead import LeadState
from hil_sim.runlog import RunLog
from hil_sim.scenario import TICK_S, Scenario
from hil_sim.sensors.tracks import TrackRadarParams
from hil_sim.simulation import Simulation
from hil_sim.traffic.ego_driver import FollowingDriver, LeadSeen
from hil_sim.traffic.events import Events
from hil_sim.traffic.metrics import traffic_metrics
from hil_sim.traffic.networks import layout
from hil_sim.traffic.radar import Post, TrafficTrackRadar, posts_along
from hil_sim.traffic.spec import TrafficEvent, TrafficSpec
from hil_sim.traffic.truth import FreeEgo, TruthLog, ttc_constant_accel_s
from hil_sim.traffic.world import Other, Pose, TrafficError, World

STEER_RATIO = 14.3
#: parked car: its centre this far beyond the road's edge plus half a car's width
PARKED_HALF_WIDTH_M = 0.9
POST_OFFSET_M = 1.2
#: no injected emergency in the last seconds of a run (its outcome would be cut off)
EMERGENCY_MARGIN_S = 15.0
#: an injected lead braking waits for a lead this close (else it would threaten nothing)
EMERGENCY_LEAD_WITHIN_M = 80.0


class TrafficWorld:
    """The world hook of a traffic run (one per :class:`Simulation`)."""

    def __init__(self, sim: Simulation, spec: TrafficSpec, cache: Path | None = None) -> None:
        self.spec = spec
        _check_route(sim.scenario, spec)
        self.world = w = World(spec, cache)
        try:
            w.warm_up()
            w.add_ego(sim.ego.speed_mps)
            for v in spec.placed:
                front = spec.ego_start_m + v.gap_m + 4.6
                w.add_vehicle(
                    v.vehicle_id, spec.ego_lane + v.lane_offset, front, v.speed_mps, v.vtype
                )
            w.start(tuple(v.vehicle_id for v in spec.placed))
            for v in spec.placed:
                if v.keep_lane:
                    w.keep_lane(v.vehicle_id)
                if v.speed_mps == 0.0:
                    w.hold_speed(v.vehicle_id, 0.0)
                else:
                    w.set_speed(v.vehicle_id, v.speed_mps)
            self.parked = [self._parked_pose(q.at_m, q.side, q.offset_m) for q in spec.parked]
        except BaseException:
            w.close()
            raise
        self.every = max(1, round(spec.step_s / TICK_S))
        self.offset_m = w.ego_distance_m - sim.ego.position_m
        self.driver = FollowingDriver(sim.scenario.driver, sim.scenario.plant.vehicle)
        self.events = Events(w, merged_events(spec, sim.scenario.duration_s, w.lanes_of_ego_road))
        self.truth = TruthLog()
        self._free: FreeEgo | None = None  # the ego without aebd's braking (truth.py)
        self._accel_1_mps2 = 0.0  # the ego's acceleration at the last SUMO step
        self._wheelbase_m = sim.scenario.plant.vehicle.wheelbase_m
        self._set_lead(sim)
        self._t_s = 0.0
        self.closed = False

    # -- the road beside the ego ------------------------------------------------------------

    def _parked_pose(self, at_m: float, side: str, offset_m: float) -> Pose:
        w = self.world
        lanes = w.lanes_of_ego_road
        lane = 0 if side == "right" else lanes - 1
        c = w.road_point(at_m, lane)
        sgn = -1.0 if side == "right" else 1.0
        lat = w.lane_width_m / 2.0 + offset_m + PARKED_HALF_WIDTH_M
        return Pose(
            c.x_m - sgn * lat * math.sin(c.heading_rad),
            c.y_m + sgn * lat * math.cos(c.heading_rad),
            c.heading_rad,
        )

    def posts(self, params: TrackRadarParams) -> list[Post]:
        """Posts along both edges of the ego's road (its route, one lap of a ring), their
        positions along it in SUMO's lane metres (as the ego's distance driven)."""
        w = self.world
        lay = w.layout
        out: list[Post] = []
        s0 = 0.0
        lanes = {e.edge_id: e.lanes for e in lay.edges}
        half = w.lane_width_m / 2.0 + POST_OFFSET_M
        left_extra = w.lane_width_m if lay.two_way else 0.0
        for k, edge in enumerate(lay.ego_route):
            sides = ((0, -1.0, half), (lanes[edge] - 1, 1.0, half + left_extra))
            for j, (lane, side, offset) in enumerate(sides):
                line = w.lane_shape(edge, lane)
                scale = w.lane_length_m(edge) / max(_length(line), 1e-6)
                base = 100_000 * (2 * k + j)
                for q in posts_along(line, side, offset, params, base):
                    out.append(replace(q, s_m=s0 + q.s_m * scale))
            s0 += w.lane_length_m(edge)
        return out

    def route_length_m(self) -> float:
        return sum(self.world.lane_length_m(e) for e in self.world.layout.ego_route)

    def track_radar(self, params: TrackRadarParams) -> TrafficTrackRadar:
        ring = self.route_length_m() if self.world.layout.ring else 0.0
        return TrafficTrackRadar(params, TICK_S, self.scene, self.posts(params), ring)

    def scene(self) -> tuple[Pose, float, float, list[Other], list[Pose]]:
        w = self.world
        s_ego = self.spec.ego_start_m + w.ego_distance_m
        return w.ego_pose, w.ego_speed_mps, s_ego, w.others_near(), self.parked

    # -- the hook ---------------------------------------------------------------------------

    def drive(
        self, sim: Simulation, inputs: driver.DriverInputs, dt_s: float
    ) -> driver.DriverState:
        if self.spec.ego_driver == "cruise":
            sc = sim.scenario
            return driver.step(sim.driver, inputs, dt_s, sc.driver, sc.plant.vehicle)
        lead = LeadSeen(sim.lead_visible, sim.gap_m, sim.lead.speed_mps)
        return self.driver.step(sim.driver, inputs, lead)

    def move(self, sim: Simulation) -> None:
        """After the plant's tick (``sim.tick`` is the new one)."""
        if sim.tick % self.every:
            ld = sim.lead
            dt = TICK_S
            v = max(ld.speed_mps + ld.accel_mps2 * dt, 0.0)
            sim.lead = LeadState(ld.position_m + 0.5 * (ld.speed_mps + v) * dt, v, ld.accel_mps2)
            return
        w = self.world
        # the run's time (SUMO's clock also counts the warm-up)
        if self.events.update(sim.t_s):
            self.driver.distract(sim.t_s)
        self._t_s = sim.t_s
        w.step(sim.ego.position_m + self.offset_m)
        self._set_lead(sim)
        yaw = w.ego_curvature_1pm * sim.ego.speed_mps
        sim.yaw_rate_radps = yaw
        v = max(sim.ego.speed_mps, 0.5)
        sim.steering_angle_rad = STEER_RATIO * math.atan(self._wheelbase_m * yaw / v)
        ld = sim.lead
        ego = sim.ego
        if not sim.active_cmd.brake_req_active:
            self._free = None
        elif self._free is None:  # from the last step before aebd's braking: the driver's
            self._free = FreeEgo(sim.t_s, ego.position_m, ego.speed_mps, self._accel_1_mps2)
        self._accel_1_mps2 = ego.accel_mps2
        ttc = prompt = math.inf
        if sim.lead_visible:
            ttc = ttc_constant_accel_s(
                sim.gap_m, ego.speed_mps - ld.speed_mps, ego.accel_mps2 - ld.accel_mps2
            )
            prompt = ttc
            if self._free is not None:
                x_f, v_f, a_f = self._free.at(sim.t_s)
                gap_f = sim.gap_m - (x_f - ego.position_m)
                prompt = ttc_constant_accel_s(gap_f, v_f - ld.speed_mps, a_f - ld.accel_mps2)
        pose = w.ego_pose
        self.truth.record(sim.t_s, ttc, pose.x_m, pose.y_m, sim.ego.position_m, prompt)

    def _set_lead(self, sim: Simulation) -> None:
        """The ground-truth in-path lead (World.in_path_lead: SUMO's leader, or a nearer
        car whose footprint overlaps the ego's lane): the ICD radar's and one-lead
        profiles', the ego's driver's and the truth TTC's."""
        lead = self.world.in_path_lead
        if lead is None:
            sim.lead_visible = False
            sim.lead = LeadState(sim.ego.position_m + 1000.0, sim.ego.speed_mps, 0.0)
            return
        sim.lead_visible = True
        sim.lead = LeadState(sim.ego.position_m + lead.gap_m, lead.speed_mps, lead.accel_mps2)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.truth.finish(self._t_s)
            self.world.close()


def _check_route(scenario: Scenario, spec: TrafficSpec) -> None:
    """An open road must be long enough for the run (at the set speed, 10 % more)."""
    lay = layout(spec.network)
    if lay.ring:
        return
    need = spec.ego_start_m + 1.1 * scenario.duration_s * scenario.driver.set_speed_mps + 50.0
    if need > lay.length_m:
        raise TrafficError(
            f"traffic: the ego's road ({spec.network.kind}, {lay.length_m:.0f} m) is too short "
            f"for {scenario.duration_s:g} s from ego_start_m = {spec.ego_start_m:g} "
            f"(needs {need:.0f} m): a longer length_m, a ring (oval) or a shorter run"
        )


def _length(points: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def traffic_simulation(
    scenario: Scenario, db: AebDatabase | None = None, cache: Path | None = None
) -> Simulation:
    """The simulation of a scenario with a ``[traffic]`` table, its world attached."""
    spec = scenario.traffic
    if spec is None:
        raise ValueError(f"scenario {scenario.name} has no [traffic] table")
    sim = Simulation(scenario, db)
    sim.world = TrafficWorld(sim, spec, cache)
    sim.trace_every = spec.trace_every
    return sim


def merged_events(spec: TrafficSpec, duration_s: float, lanes: int) -> list[TrafficEvent]:
    """The scenario's events and, every ``emergency_every_s`` or so (seeded), an injected
    emergency: the lead brakes at 6-9 m/s^2, or (with a next lane) a car cuts in 15-30 m
    ahead at 20-40 km/h less."""
    out = list(spec.events)
    if spec.emergency_every_s > 0.0:
        rng = random.Random(spec.seed * 7919 + 17)
        every = spec.emergency_every_s
        t = every * rng.uniform(0.5, 1.0)
        while t < duration_s - EMERGENCY_MARGIN_S:
            if lanes > 1 and rng.random() < 0.5:
                ev = TrafficEvent(
                    "cut_in",
                    round(t, 2),
                    gap_m=rng.uniform(15.0, 30.0),
                    rel_speed_mps=-rng.uniform(20.0, 40.0) / 3.6,
                    lane_offset=1 if spec.ego_lane + 1 < lanes else -1,
                )
            else:
                ev = TrafficEvent(
                    "brake",
                    round(t, 2),
                    decel_mps2=rng.uniform(6.0, 9.0),
                    hold_s=4.0,
                    within_m=EMERGENCY_LEAD_WITHIN_M,
                )
            out.append(ev)
            t += every * rng.uniform(0.75, 1.25)
    return sorted(out, key=lambda e: e.time_s)


def traffic_report(sim: Simulation, log: RunLog) -> dict[str, object] | None:
    """The traffic columns of a run's report (None: not a traffic run)."""
    w = traffic_world(sim)
    if w is None:
        return None
    w.close()
    fired = [t for ev, t, _v in w.events.fired if ev.distract]
    return traffic_metrics(sim, log, w.truth, fired)


def traffic_world(sim: Simulation) -> TrafficWorld | None:
    w = sim.world
    return w if isinstance(w, TrafficWorld) else None
