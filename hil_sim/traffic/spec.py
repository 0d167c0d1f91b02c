"""A scenario's ``[traffic]`` table: a SUMO network and demand instead of a scripted lead.

Validated into a frozen :class:`TrafficSpec` (no SUMO imported here). docs/traffic.md has
the schema; each error is one line naming the key (``traffic.events[1].kind: ...``).
Positions are along the ego's route from where it starts (``gap_m``: ahead of the ego's
front bumper, to the other's rear bumper), lanes are counted from the right (0) or given
relative to the ego's (``lane_offset``: +1 the next lane to the left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hil_sim.toml_fields import (
    ScenarioError,
    check_keys,
    read_num,
    read_speed,
    read_str,
    read_table,
)
from hil_sim.traffic.networks import NetworkError, NetworkSpec

EVENT_KINDS = ("brake", "cut_in", "cut_out", "lane_change")


@dataclass(frozen=True, slots=True)
class PlacedVehicle:
    """A vehicle put on the road at the start, relative to the ego."""

    vehicle_id: str
    lane_offset: int
    gap_m: float
    speed_mps: float
    keep_lane: bool = True
    vtype: str = "car"


@dataclass(frozen=True, slots=True)
class Parked:
    """A stationary vehicle beside the road (on the shoulder), at ``at_m`` along the ego's
    route, ``offset_m`` beyond the road's edge (right or left)."""

    at_m: float
    side: str = "right"
    offset_m: float = 1.0


@dataclass(frozen=True, slots=True)
class TrafficEvent:
    """``brake``: ``vehicle`` (an id, or ``lead``: the ego's lead then) brakes at
    ``decel_mps2`` down to ``until_speed_mps`` and holds it ``hold_s``; ``cut_in``: a car
    appears in the next lane
    (``lane_offset``) ``gap_m`` ahead at the ego's speed plus ``rel_speed_mps`` and changes
    into the ego's lane (SUMO's lane change: 2 s); ``cut_out``: the lead changes to the next lane,
    revealing what is ahead of it (both on the lead: once it is within ``within_m``, up to
    ``LATE_S`` late, else not at all); ``lane_change``: ``vehicle`` to the lane ``lane_offset``
    from the ego's. ``distract``: the ego's driver does not react from the event on (AEB's
    case: an injected emergency)."""

    kind: str
    time_s: float
    vehicle: str = "lead"
    decel_mps2: float = 0.0
    until_speed_mps: float = 0.0
    gap_m: float = 20.0
    rel_speed_mps: float = 0.0
    lane_offset: int = 1
    hold_s: float = 3.0
    distract: bool = True
    within_m: float = math.inf  # brake, cut_out of the lead: only once it is this close


@dataclass(frozen=True, slots=True)
class TrafficSpec:
    network: NetworkSpec
    seed: int = 1
    flow_veh_per_h: float = 0.0  # an open road: vehicles per hour entering, all lanes
    vehicles: int = 0  # a ring: vehicles on it at the start
    truck_share: float = 0.1
    warmup_s: float = 0.0
    ego_lane: int = 1
    ego_start_m: float = 100.0
    ego_driver: str = "follow"  # follow traffic (a car-following driver) or "cruise"
    step_s: float = 0.01
    placed: tuple[PlacedVehicle, ...] = ()
    parked: tuple[Parked, ...] = ()
    events: tuple[TrafficEvent, ...] = ()
    emergency_every_s: float = 0.0  # injected emergencies at seeded times (0: none)
    trace_every: int = 1  # keep every n-th tick of the trace (hours of traffic: 50)


def _int(t: dict[str, Any], key: str, p: str, default: int, lo: int, hi: int) -> int:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ScenarioError(f"{p}{key}: must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def _bool(t: dict[str, Any], key: str, p: str, default: bool) -> bool:
    v = t.get(key, default)
    if not isinstance(v, bool):
        raise ScenarioError(f"{p}{key}: must be true or false, got {v!r}")
    return v


def _tables(t: dict[str, Any], key: str, p: str) -> list[tuple[str, dict[str, Any]]]:
    raw = t.get(key, [])
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        raise ScenarioError(f"{p}{key}: must be an array of tables ([[traffic.{key}]])")
    return [(f"{p}{key}[{i}].", x) for i, x in enumerate(raw)]


def _network(t: dict[str, Any]) -> NetworkSpec:
    p = "traffic."
    try:
        return NetworkSpec(
            kind=read_str(t, "network", p),
            lanes=_int(t, "lanes", p, 3, 1, 5),
            radius_m=read_num(t, "radius_m", p, 500.0),
            angle_deg=read_num(t, "angle_deg", p, 45.0),
            length_m=read_num(t, "length_m", p, 3000.0),
            speed_limit_mps=read_speed(t, "speed_limit", p, 36.1),
        )
    except NetworkError as err:
        raise ScenarioError(f"{p}{err}") from None


def _placed(q: str, v: dict[str, Any]) -> PlacedVehicle:
    check_keys(v, q, {"id", "lane_offset", "gap_m", "speed_kph", "speed_mps", "keep_lane", "type"})
    vtype = read_str(v, "type", q, "car")
    if vtype not in ("car", "truck"):
        raise ScenarioError(f"{q}type: {vtype!r} is not one of car, truck")
    return PlacedVehicle(
        read_str(v, "id", q),
        _int(v, "lane_offset", q, 0, -4, 4),
        read_num(v, "gap_m", q, lo=-200.0, hi=1000.0),
        read_speed(v, "speed", q),
        _bool(v, "keep_lane", q, True),
        vtype,
    )


def _event(q: str, e: dict[str, Any]) -> TrafficEvent:
    keys = {"kind", "time_s", "vehicle", "decel_mps2", "until_speed_kph", "until_speed_mps"}
    keys |= {
        "gap_m",
        "rel_speed_kph",
        "rel_speed_mps",
        "lane_offset",
        "hold_s",
        "distract",
        "within_m",
    }
    check_keys(e, q, keys)
    kind = read_str(e, "kind", q)
    if kind not in EVENT_KINDS:
        raise ScenarioError(f"{q}kind: {kind!r} is not one of {', '.join(EVENT_KINDS)}")
    rel = 0.0
    if "rel_speed_kph" in e or "rel_speed_mps" in e:
        kph = "rel_speed_kph" in e
        raw = float(read_num(e, "rel_speed_kph" if kph else "rel_speed_mps", q, lo=-200, hi=200))
        rel = raw / 3.6 if kph else raw
    return TrafficEvent(
        kind,
        read_num(e, "time_s", q, lo=0.0),
        read_str(e, "vehicle", q, "lead"),
        read_num(e, "decel_mps2", q, 6.0 if kind == "brake" else 0.0, lo=0.0, hi=12.0),
        read_speed(e, "until_speed", q, 0.0),
        read_num(e, "gap_m", q, 20.0, lo=1.0, hi=300.0),
        rel,
        _int(e, "lane_offset", q, 1, -4, 4),
        read_num(e, "hold_s", q, 3.0, lo=0.0, hi=3600.0),
        _bool(e, "distract", q, True),
        read_num(e, "within_m", q, math.inf, lo=1.0),
    )


def parse_traffic(data: dict[str, Any]) -> TrafficSpec | None:
    """The ``[traffic]`` table of a scenario document, or None when it has none."""
    if "traffic" not in data:
        return None
    t = read_table(data, "traffic")
    p = "traffic."
    check_keys(
        t,
        p,
        {
            "network",
            "lanes",
            "radius_m",
            "angle_deg",
            "length_m",
            "speed_limit_kph",
            "speed_limit_mps",
            "seed",
            "flow_veh_per_h",
            "vehicles",
            "truck_share",
            "warmup_s",
            "ego_lane",
            "ego_start_m",
            "ego_driver",
            "vehicles_placed",
            "parked",
            "events",
            "emergency_every_s",
            "trace_every",
        },
    )
    net = _network(t)
    driver = read_str(t, "ego_driver", p, "follow")
    if driver not in ("follow", "cruise"):
        raise ScenarioError(f"{p}ego_driver: {driver!r} is not one of follow, cruise")
    parked: list[Parked] = []
    for q, v in _tables(t, "parked", p):
        check_keys(v, q, {"at_m", "side", "offset_m"})
        side = read_str(v, "side", q, "right")
        if side not in ("right", "left"):
            raise ScenarioError(f"{q}side: {side!r} is not one of right, left")
        parked.append(Parked(read_num(v, "at_m", q, lo=0.0), side, read_num(v, "offset_m", q, 1.0)))
    events = tuple(_event(q, e) for q, e in _tables(t, "events", p))
    if [e.time_s for e in events] != sorted(e.time_s for e in events):
        raise ScenarioError(f"{p}events: must be in time order of time_s")
    ego_lane = _int(t, "ego_lane", p, min(1, net.lanes - 1), 0, net.lanes - 1)
    return TrafficSpec(
        network=net,
        seed=_int(t, "seed", p, 1, 0, 2**31 - 1),
        flow_veh_per_h=read_num(t, "flow_veh_per_h", p, 0.0, lo=0.0, hi=12000.0),
        vehicles=_int(t, "vehicles", p, 0, 0, 500),
        truck_share=read_num(t, "truck_share", p, 0.1, lo=0.0, hi=1.0),
        warmup_s=read_num(t, "warmup_s", p, 0.0, lo=0.0, hi=600.0),
        ego_lane=ego_lane,
        ego_start_m=read_num(t, "ego_start_m", p, 100.0, lo=0.0),
        ego_driver=driver,
        placed=tuple(_placed(q, v) for q, v in _tables(t, "vehicles_placed", p)),
        parked=tuple(parked),
        events=events,
        emergency_every_s=read_num(t, "emergency_every_s", p, 0.0, lo=0.0, hi=86400.0),
        trace_every=_int(t, "trace_every", p, 1, 1, 5000),
    )
