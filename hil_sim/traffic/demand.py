"""The demand of a run as a SUMO routes file: vehicle types, routes, flows or a filled ring.

An open road gets flows (``flow_veh_per_h`` split over the layout's routes by their share,
departing on random lanes at their desired speed); a ring gets ``vehicles`` cars placed
evenly round it at the start, whose route repeats for as long as the run lasts. Drivers
differ (``speedFactor`` normal around 1, ``sigma`` 0.5: SUMO's Krauss driver dawdles), so
that lanes change and gaps open and close. The ego's type and route are defined here too
(hil_sim adds the ego itself; its decel is what the others assume of it when they keep
their gaps, not what it does: hil_sim moves it).

SUMO's drivers decide (car following, lane changes) every ``DRIVER_ACTION_STEP_S`` (SUMO's
``actionStepLength``: a reaction interval), while every vehicle still moves every step
(10 ms); the ego and any vehicle an event or a placement takes over act every step
(:meth:`hil_sim.traffic.world.World.take_over`). Deciding every 10 ms cost SUMO twice the
CPU for no visible difference (docs/performance.md).
"""

from __future__ import annotations

import math
from pathlib import Path

from hil_sim.traffic.networks import Layout
from hil_sim.traffic.spec import TrafficSpec

EGO_TYPE = "ego"
#: how often SUMO's own drivers decide (s); a multiple of any step a scenario may use
DRIVER_ACTION_STEP_S = 0.1
EGO_ROUTE = "ego_route"
#: laps a ring route repeats: more than any run drives
RING_REPEAT = 400

_TYPES = """  <vType id="car" vClass="passenger" length="4.6" width="1.8" minGap="2.5" accel="2.6"
    decel="4.5" emergencyDecel="9.0" sigma="0.5" tau="1.2" maxSpeed="50"
    speedFactor="normc(1.0,0.1,0.75,1.25)" lcStrategic="1" lcSpeedGain="1" lcCooperative="1"
    actionStepLength="{action}"/>
  <vType id="truck" vClass="truck" length="12.0" width="2.5" minGap="3.0" accel="1.2"
    decel="4.0" emergencyDecel="7.0" sigma="0.3" tau="1.5" maxSpeed="25"
    speedFactor="normc(1.0,0.05,0.9,1.1)" actionStepLength="{action}"/>
  <vType id="ego" vClass="passenger" length="4.8" width="1.85" minGap="0" accel="4"
    decel="4.5" emergencyDecel="9" sigma="0" maxSpeed="70" color="1,0,0"/>
  <vTypeDistribution id="mix" vTypes="car truck" probabilities="{car} {truck}"/>
"""


def routes_xml(spec: TrafficSpec, lay: Layout) -> str:
    s = spec
    types = _TYPES.format(
        car=1.0 - s.truck_share,
        truck=s.truck_share,
        action=DRIVER_ACTION_STEP_S,
    )
    repeat = f' repeat="{RING_REPEAT}"' if lay.ring else ""
    lines = ["<routes>", types.rstrip("\n")]
    lines.append(f'  <route id="{EGO_ROUTE}" edges="{" ".join(lay.ego_route)}"{repeat}/>')
    for r in lay.routes:
        lines.append(f'  <route id="r_{r.route_id}" edges="{" ".join(r.edges)}"{repeat}/>')
    if lay.ring and s.vehicles > 0:
        lines += _ring_vehicles(s, lay)
    elif s.flow_veh_per_h > 0.0:
        total = sum(r.share for r in lay.routes)
        for r in lay.routes:
            per_h = s.flow_veh_per_h * r.share / total
            lines.append(
                f'  <flow id="f_{r.route_id}" type="mix" route="r_{r.route_id}" begin="0" '
                f'end="86400" vehsPerHour="{per_h:.1f}" departLane="random" '
                'departSpeed="desired" departPos="base"/>'
            )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


def _ring_vehicles(s: TrafficSpec, lay: Layout) -> list[str]:
    """Evenly round each ring route (each direction of a two-way ring), at the start."""
    out: list[str] = []
    per_route = max(1, s.vehicles // len(lay.routes))
    for r in lay.routes:
        first_edge_m = lay.length_m / 2.0  # each ring route has two edges of half a lap
        lanes = r.lanes
        # first lap only on the first edge, so that every departPos is on it
        for i in range(per_route):
            pos = (i + 0.5) * first_edge_m / per_route
            lane = lanes[i % len(lanes)]
            out.append(
                f'  <vehicle id="{r.route_id}.{i}" type="mix" route="r_{r.route_id}" depart="0" '
                f'departPos="{pos:.1f}" departLane="{lane}" departSpeed="desired"/>'
            )
    return out


def write_routes(spec: TrafficSpec, lay: Layout, folder: Path) -> Path:
    path = folder / "demand.rou.xml"
    path.write_text(routes_xml(spec, lay), encoding="utf-8")
    return path


def ring_density_veh_per_km(spec: TrafficSpec, lay: Layout) -> float:
    return spec.vehicles / max(lay.length_m / 1000.0, math.ulp(1.0))
