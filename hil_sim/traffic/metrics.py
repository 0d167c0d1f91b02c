"""What a traffic run counts: activations per 1,000 km, prompted or not, and emergencies.

From the controller's AEB_STATUS (every 20 ms) and the run's truth
(:class:`~hil_sim.traffic.truth.TruthLog`):

- an **FCW** is a rising edge of AEB_STATUS.FCW, a **partial braking** an entry into
  PARTIAL_RECOVERY or PARTIAL_RELEASE from outside them, a **FULL** an entry into FULL;
- each is **unprompted** when no object in the ego's lane had a true constant-acceleration
  TTC under 3 s at any time in the second before it (issue 25's definition). The TTC is
  the true one with aebd's own braking taken out (the ego's acceleration held at what it
  was when aebd's request became active, :mod:`hil_sim.traffic.truth`), so that a FULL
  that follows partial braking against a real threat is prompted by it. A partial braking
  started at TTC* 5 s against a lead braking hard still counts unprompted until the true
  TTC is under 3 s (the definition's threshold is below the paper's 5 s): ``n_KIND_unprompted_calm``
  counts the unprompted ones outside every injected emergency's window too (from the event
  to ``EMERGENCY_WINDOW_S`` after it), and ``emergencies_json`` has the events' times;
- an **injected emergency** (an event that distracts the ego's driver) is avoided when the
  run has no collision in the ``EMERGENCY_WINDOW_S`` after it; its impact speed otherwise;
  ``full_in_time``: FULL (or a collision-free stop by partial braking) within the window.

:func:`activations` gives each activation's time and place (the report's map).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from aebd.icd import AebState
from hil_sim.runlog import RunLog
from hil_sim.scenario import TICK_S
from hil_sim.simulation import Simulation
from hil_sim.traffic.truth import TruthLog

EMERGENCY_WINDOW_S = 10.0
KINDS = ("fcw", "partial", "full")
_PARTIAL = (int(AebState.PARTIAL_RECOVERY), int(AebState.PARTIAL_RELEASE))


@dataclass(frozen=True, slots=True)
class Activation:
    kind: str  # fcw | partial | full
    t_s: float
    x_m: float
    y_m: float
    prompted: bool
    ttc_s: float  # the lowest true TTC in the second before it


def activations(log: RunLog, truth: TruthLog) -> list[Activation]:
    out: list[Activation] = []
    fcw = partial = full = False
    for k, st in zip(log.status_ticks, log.statuses, strict=True):
        t = k * TICK_S
        now = (bool(st.fcw), int(st.state) in _PARTIAL, int(st.state) == int(AebState.FULL))
        for kind, was, is_now in zip(KINDS, (fcw, partial, full), now, strict=True):
            if is_now and not was:
                x, y = truth.where(t)
                ttc = truth.lowest_ttc_s(t)
                out.append(Activation(kind, round(t, 3), x, y, truth.prompted(t), ttc))
        fcw, partial, full = now
    return out


def _ttc(ttc_s: float) -> float | None:
    return round(ttc_s, 2) if math.isfinite(ttc_s) else None


def _per_1000km(n: int, km: float) -> float | None:
    return round(1000.0 * n / km, 3) if km > 0.0 else None


def traffic_metrics(
    sim: Simulation, log: RunLog, truth: TruthLog, fired_s: list[float]
) -> dict[str, Any]:
    """The row's traffic columns (``fired_s``: when each injected emergency happened)."""
    acts = activations(log, truth)
    km = truth.distance_m / 1000.0
    out: dict[str, Any] = {
        "traffic_distance_km": round(km, 4),
        "traffic_hours": round(sim.t_s / 3600.0, 5),
        "min_ttc_true_s": round(truth.min_ttc_s, 3) if math.isfinite(truth.min_ttc_s) else None,
    }

    def in_emergency(t_s: float) -> bool:
        return any(t <= t_s <= t + EMERGENCY_WINDOW_S for t in fired_s)

    for kind in KINDS:
        n = sum(1 for a in acts if a.kind == kind)
        u = sum(1 for a in acts if a.kind == kind and not a.prompted)
        calm = sum(1 for a in acts if a.kind == kind and not a.prompted and not in_emergency(a.t_s))
        out[f"n_{kind}"] = n
        out[f"n_{kind}_unprompted"] = u
        out[f"n_{kind}_unprompted_calm"] = calm
        out[f"{kind}_per_1000km"] = _per_1000km(n, km)
        out[f"{kind}_unprompted_per_1000km"] = _per_1000km(u, km)
        out[f"{kind}_unprompted_calm_per_1000km"] = _per_1000km(calm, km)
    collision_s = sim.t_s if sim.collision else math.inf
    hit = [t for t in fired_s if t <= collision_s <= t + EMERGENCY_WINDOW_S]
    braked = [
        t
        for t in fired_s
        if any(a.kind in ("full", "partial") and t <= a.t_s <= t + EMERGENCY_WINDOW_S for a in acts)
    ]
    out["emergencies"] = len(fired_s)
    out["emergencies_json"] = json.dumps([round(t, 3) for t in fired_s])
    out["emergencies_avoided"] = len(fired_s) - len(hit)
    out["emergencies_braked"] = len(braked)
    out["emergency_impact_speed_kph"] = round(sim.impact_speed_mps * 3.6, 3) if hit else 0.0
    out["activations_json"] = json.dumps(
        [[a.kind, a.t_s, round(a.x_m, 1), round(a.y_m, 1), a.prompted, _ttc(a.ttc_s)] for a in acts]
    )
    return out


def long_run_report(sim: Simulation, log: RunLog) -> dict[str, Any]:
    """The report of a run whose trace keeps every n-th tick only (hours of traffic): what
    the campaign reads, from the run's state and the controller's statuses."""
    n = sim.tick
    states = sorted({AebState(int(st.state)).name for st in log.statuses})
    ticks = zip(log.status_ticks, log.statuses, strict=True)
    fcw = next((k * TICK_S for k, st in ticks if st.fcw), None)
    full = next(
        (
            k * TICK_S
            for k, st in zip(log.status_ticks, log.statuses, strict=True)
            if int(st.state) == int(AebState.FULL)
        ),
        None,
    )
    return {
        "scenario": sim.scenario.name,
        "mode": log.mode,
        "bus": log.bus,
        "ticks": n,
        "duration_s": round(n * TICK_S, 3),
        "completed": log.error is None and (sim.collision or n >= sim.scenario.n_ticks),
        "error": log.error,
        "collision": bool(sim.collision),
        "impact_speed_mps": round(sim.impact_speed_mps, 3) if sim.collision else 0.0,
        "first_fcw_s": fcw,
        "first_full_s": full,
        "first_brake_request_s": None,
        "states_seen": states,
        "statuses_received": len(log.statuses),
        "clock_retries": log.clock_retries,
        "missed_cmds": log.missed_cmds,
        "wall_s": round(log.wall_s, 3),
        "x_realtime": round(n * TICK_S / log.wall_s, 2) if log.wall_s > 0 else None,
        "brake_cmd_count": len(log.cmd_hex),
        "brake_cmd_sha256": log.cmd_sha256(),
        "trace_every": sim.trace_every,
        "expectations": {},
        "expectations_met": log.error is None,
    }
