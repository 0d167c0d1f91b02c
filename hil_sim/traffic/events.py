"""Events SUMO does not make by itself, injected through TraCI (libsumo) at their time.

- ``brake``: the vehicle (``lead``: the ego's lead at that time) brakes at ``decel_mps2``
  (no limit of its driver model: speed mode 0) down to ``until_speed_mps``, holds that
  speed ``hold_s``, then drives on its own again.
- ``cut_in``: a car is put in the next lane ``gap_m`` ahead of the ego (its rear bumper
  abreast of the ego lane's point ``gap_m`` ahead of the ego's front bumper, measured along
  the ego's lane) at the ego's speed plus ``rel_speed_mps`` and, one step later, changes
  into the ego's lane (no courtesy: lane-change mode 0); it holds its speed for 4 s.
- ``cut_out``: the lead changes to the next lane, revealing what is ahead of it (a placed
  vehicle at speed 0 is a stopped car).
- ``lane_change``: a placed vehicle to the lane ``lane_offset`` from the ego's.

Each event that distracts the ego's driver is an *injected emergency*; :attr:`fired` has
(event, time, vehicle) of each, for the campaign's avoided share and impact speed.

An event on the lead with ``within_m`` (the injected ``brake`` emergencies) also waits for a
lead that has been the ego's lead for ``LEAD_SETTLED_S``, SUMO's lane-change duration: SUMO
makes a car that starts changing into the ego's lane its leader at once, while it is still
wholly in the next lane. Firing then was a cut-in and a hard braking in one, unavoidable
(docs/traffic.md, "Injected events": seed 1920825775 at 1470.2 s, a car 10.9 m ahead,
3.5 m to the left, braking at 8.9 m/s^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hil_sim.traffic.spec import TrafficEvent
from hil_sim.traffic.world import EGO, World

CUT_IN_HOLD_S = 4.0
#: the cut-in's vehicle type ("car", demand.py)
CAR_LENGTH_M = 4.6
#: an event on the lead with ``within_m`` waits for a lead that has been the lead this long:
#: SUMO's lane change (``--lanechange.duration``, world.py), so that it is in the lane
LEAD_SETTLED_S = 2.0
#: an event on the lead waits this long at most for the lead to come within ``within_m``
LATE_S = 120.0


@dataclass(slots=True)
class _Braking:
    vehicle: str
    speed_mps: float
    event: TrafficEvent
    held_since: float | None = None


@dataclass(slots=True)
class Events:
    world: World
    pending: list[TrafficEvent]
    fired: list[tuple[TrafficEvent, float, str]] = field(default_factory=list)
    _braking: list[_Braking] = field(default_factory=list)
    _lane_change_next: list[tuple[str, int]] = field(default_factory=list)
    _release_at: list[tuple[float, str]] = field(default_factory=list)
    _n: int = 0
    _lead_id: str | None = None
    _lead_since_s: float = 0.0

    def update(self, t_s: float) -> bool:
        """Fire what is due at ``t_s``, step what runs; True when the driver is to be
        distracted now."""
        w = self.world
        distract = False
        lead = w.leader
        lead_id = lead.vehicle_id if lead is not None else None
        if lead_id != self._lead_id:
            self._lead_id, self._lead_since_s = lead_id, t_s
        for changing, lane in self._lane_change_next:
            if w.exists(changing):
                w.change_lane(changing, lane)
        self._lane_change_next.clear()
        waiting: list[TrafficEvent] = []
        while self.pending and self.pending[0].time_s <= t_s + 1e-9:
            ev = self.pending.pop(0)
            if not self._lead_close(ev, t_s):
                if t_s - ev.time_s < LATE_S:
                    waiting.append(ev)
                continue
            vid = self._fire(ev, t_s)
            if vid is not None:
                self.fired.append((ev, t_s, vid))
                distract = distract or ev.distract
        self.pending[:0] = waiting
        self._step_braking(t_s)
        for when, released in [r for r in self._release_at if r[0] <= t_s]:
            self._release_at.remove((when, released))
            if w.exists(released):
                w.hold_speed(released, None)
        return distract

    def _lead_close(self, ev: TrafficEvent, t_s: float) -> bool:
        """An event on the lead with ``within_m``: is the lead that close now, and has it
        been the lead for ``LEAD_SETTLED_S`` (in the lane, not changing into it)?"""
        if ev.kind not in ("brake", "cut_out") or ev.vehicle != "lead" or ev.within_m == math.inf:
            return True
        lead = self.world.leader
        settled = t_s - self._lead_since_s >= LEAD_SETTLED_S - 1e-9
        return lead is not None and lead.gap_m <= ev.within_m and settled

    def _target(self, name: str) -> str | None:
        if name == "lead":
            lead = self.world.leader
            return lead.vehicle_id if lead is not None else None
        return name if self.world.exists(name) else None

    def _fire(self, ev: TrafficEvent, t_s: float) -> str | None:
        w = self.world
        ego_lane = w.ego_lane_index()
        if ev.kind == "brake":
            vid = self._target(ev.vehicle)
            if vid is None:
                return None
            w.keep_lane(vid)
            self._braking.append(_Braking(vid, w.speed_of(vid), ev))
            return vid
        if ev.kind == "cut_in":
            self._n += 1
            vid = f"cut_in{self._n}"
            lane = ego_lane + ev.lane_offset
            # its rear bumper abreast of the ego lane's point gap_m ahead (along the ego's
            # lane: the next lane's own lane metres are not the ego lane's on a curve), plus
            # what the ego drives in the step SUMO inserts it (after moving the others)
            ahead = ev.gap_m + w.ego_speed_mps * w.step_s
            edges_on, rear = w.abreast_ahead(lane, ahead)
            speed = w.ego_speed_mps + ev.rel_speed_mps
            w.add_vehicle_here(vid, lane, rear + CAR_LENGTH_M, speed, "car", edges_on)
            w.hold_speed(vid, w.ego_speed_mps + ev.rel_speed_mps)
            self._lane_change_next.append((vid, ego_lane))
            self._release_at.append((t_s + CUT_IN_HOLD_S, vid))
            return vid
        if ev.kind == "cut_out":
            vid = self._target("lead")
            if vid is None:
                return None
            w.change_lane(vid, ego_lane + ev.lane_offset)
            return vid
        vid = self._target(ev.vehicle)  # lane_change
        if vid is None or vid == EGO:
            return None
        w.change_lane(vid, ego_lane + ev.lane_offset)
        return vid

    def _step_braking(self, t_s: float) -> None:
        w = self.world
        dt = w.step_s
        for b in list(self._braking):
            if not w.exists(b.vehicle):
                self._braking.remove(b)
                continue
            ev = b.event
            if b.held_since is None:
                b.speed_mps = max(b.speed_mps - ev.decel_mps2 * dt, ev.until_speed_mps)
                if b.speed_mps <= ev.until_speed_mps:
                    b.held_since = t_s
                w.hold_speed(b.vehicle, b.speed_mps)
            elif t_s - b.held_since >= ev.hold_s:
                w.hold_speed(b.vehicle, None)
                self._braking.remove(b)
