"""The timeline of each injected emergency of one traffic campaign run, scan by scan.

    PYTHONPATH=. python -m bench.cutin_timeline traffic_highway_toyota 643172102

For every injected event (a cut-in's car by its id, a braking by the lead's): the ground
truth of the event's car (range and lateral offset of its nearest face's centre, its near
edge's lateral distance from the ego's axis, SUMO's lane, whether SUMO has it as the ego's
leader), what the radar reported in that car's slot (range, lateral, VALID, NEW_TRACK),
the track selector's lead (slot and reason), the lead-consistency rule's verdict
(confirmed) and the control core's TTC* and state. A run of the campaign, in process, as
``tools/campaign_run.py`` does; the hooks only record (a bench, not a tool of the build).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from typing import Any

import libsumo as ls

import aebd.runtime.vehicle_inputs as vin
from aebd.runtime.cycle import ControlCycle
from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import load_campaign
from hil_sim.campaign.worker import run_in_process
from hil_sim.scenario import TICK_S
from hil_sim.traffic import events as events_mod
from hil_sim.traffic.radar import TrafficTrackRadar, nearest_face
from hil_sim.traffic.simulation import TrafficWorld


@dataclass(slots=True)
class Record:
    fired: list[tuple[float, str, str]] = field(default_factory=list)
    # per scan: sim time, {vid: truth tuple}, leader id, {vid: slot}
    truth: list[tuple[float, dict[str, tuple[float, ...]], str | None, dict[str, int]]] = field(
        default_factory=list
    )
    # per select_lead: core time, ego speed, tracks, selection
    scans: list[tuple[float, float, list[Any], Any]] = field(default_factory=list)
    # per control cycle (changes only): core time, state, ttc, lead_valid, gap, confirmed
    cycles: list[tuple[float, str, float, bool, float, bool]] = field(default_factory=list)
    watched: set[str] = field(default_factory=set)
    world: TrafficWorld | None = None


REC = Record()


def _hook() -> None:
    fire = events_mod.Events._fire

    def _fire(self: events_mod.Events, ev: Any, t_s: float) -> str | None:
        vid = fire(self, ev, t_s)
        if vid is not None:
            REC.fired.append((t_s, ev.kind, vid))
            REC.watched.add(vid)
        return vid

    events_mod.Events._fire = _fire  # type: ignore[method-assign]

    init = TrafficWorld.__init__

    def _init(self: TrafficWorld, *a: Any, **k: Any) -> None:
        init(self, *a, **k)
        REC.world = self

    TrafficWorld.__init__ = _init  # type: ignore[method-assign]

    measure = TrafficTrackRadar.measure

    def _measure(self: TrafficTrackRadar, tick: int, lead: Any, ego: Any) -> Any:
        out = measure(self, tick, lead, ego)
        if out is None or REC.world is None:
            return out
        pose, _v, _s, others, _p = self._scene()
        w = REC.world.world
        leader = w.leader.vehicle_id if w.leader is not None else None
        if leader is not None and leader.startswith("cut_in"):
            REC.watched.add(leader)
        truth: dict[str, tuple[float, ...]] = {}
        for o in others:
            if o.vehicle_id not in REC.watched:
                continue
            long_m, lat_m = nearest_face(pose, o)
            edge_m = abs(lat_m) - 0.5 * o.width_m
            dpsi = o.pose.heading_rad - pose.heading_rad
            lat_v = o.speed_mps * math.sin(dpsi)
            lane = float(ls.vehicle.getLaneIndex(o.vehicle_id))
            truth[o.vehicle_id] = (long_m, lat_m, edge_m, lat_v, lane, o.width_m)
        slots = {k: t.slot for k, t in self.slots._tracks.items() if k in REC.watched}
        REC.truth.append((tick * TICK_S, truth, leader, slots))
        return out

    TrafficTrackRadar.measure = _measure  # type: ignore[method-assign]

    select = getattr(vin, "select_lead")  # noqa: B009 (the name the input stage calls)

    def _select(params: Any, state: Any, tracks: Any, ego: float, yaw: Any, t_s: float) -> Any:
        st, sel = select(params, state, tracks, ego, yaw, t_s)
        REC.scans.append((t_s, ego, list(tracks), sel))
        return st, sel

    setattr(vin, "select_lead", _select)  # noqa: B010

    cinit = ControlCycle.__init__

    def _cinit(self: ControlCycle, *a: Any, **k: Any) -> None:
        cinit(self, *a, **k)
        self.observer = _observe

    ControlCycle.__init__ = _cinit  # type: ignore[method-assign]


def _observe(now_s: float, cycle: ControlCycle) -> None:
    out = cycle.last_outputs
    inp = cycle.core_inputs
    if out is None or inp is None:
        return
    stage = cycle.inputs
    track = getattr(stage, "lead_track", None)
    confirmed = bool(getattr(track, "confirmed", False))
    t = cycle.core_time_s(now_s)
    row = (t, out.state.name, out.ttc_star_s, inp.lead_valid, inp.gap_m, confirmed)
    last = REC.cycles[-1] if REC.cycles else None
    ttc_bucket = round(min(out.ttc_star_s, 99.0), 1)
    if (
        last is None
        or last[1:2] != row[1:2]
        or last[3] != row[3]
        or last[5] != row[5]
        or round(min(last[2], 99.0), 1) != ttc_bucket
    ):
        REC.cycles.append(row)


def _nearest(rows: list[Any], t: float) -> Any:
    best = None
    for r in rows:
        if r[0] <= t + 1e-9:
            best = r
        else:
            break
    return best


def report(rec: Record, before_s: float, after_s: float) -> None:
    """One table per injected event: the scans from ``before_s`` before it to ``after_s``
    after it (the core's clock and the simulation's both count from the run's start)."""
    scans = rec.scans
    for t_ev, kind, vid in rec.fired:
        print(f"\n=== {kind} {vid} fired at {t_ev:.2f} s")
        for t, truth, leader, slots in rec.truth:
            if not (t_ev - before_s <= t <= t_ev + after_s):
                continue
            tr = truth.get(vid)
            slot = slots.get(vid)
            scan = _nearest(scans, t)
            cyc = _nearest(rec.cycles, t)
            rep = "-"
            sel = "-"
            if scan is not None:
                s_sel = scan[3]
                sel = f"{s_sel.track_id:>2} {s_sel.reason:<9}"
                if slot is not None:
                    rep = "miss"
                    for r in scan[2]:
                        if r.track_id == slot:
                            flag = ("V" if r.valid else "-") + ("N" if r.new_track else "-")
                            rep = f"{r.long_dist_m:6.1f} {r.lat_dist_m:+5.2f} {flag}"
            gt = "-" * 36
            if tr is not None:
                gt = (
                    f"x {tr[0]:6.1f} y {tr[1]:+5.2f} edge {tr[2]:+5.2f} "
                    f"vy {tr[3]:+5.2f} L{int(tr[4])}"
                )
            c = ""
            if cyc is not None:
                c = f"{cyc[1]:<8} ttc {min(cyc[2], 99.0):5.2f} lv {int(cyc[3])} conf {int(cyc[5])}"
            lead = "LEAD" if leader == vid else "    "
            s = f"{slot:>2}" if slot is not None else " -"
            print(f"{t:8.2f} {gt} {lead} slot {s} {rep:<17} sel {sel} {c}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign")
    ap.add_argument("seed", type=int)
    ap.add_argument("--before", type=float, default=0.3, help="seconds before each event")
    ap.add_argument("--after", type=float, default=3.0, help="seconds after each event")
    args = ap.parse_args(argv)
    _hook()
    spec = load_campaign(args.campaign)
    run = next(r for r in expand(spec) if r.seed == args.seed)
    rep = run_in_process(run, spec.controller).report
    for k in ("collision", "impact_speed_mps", "traffic_distance_km", "emergencies"):
        print(f"{k} = {rep.get(k)}")
    print(f"emergencies_avoided = {rep.get('emergencies_avoided')}")
    report(REC, args.before, args.after)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
