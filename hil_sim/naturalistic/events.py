"""Events of a shadow run, with their context, and an episode's summary (docs/naturalistic.md).

An event starts where the controller's AEB_STATUS (every 20 ms) enters it:

- ``FCW``: the warning comes on;
- ``PARTIAL``: PARTIAL_RECOVERY entered from STANDBY (a new partial braking, not a new plan
  of one already under way);
- ``FULL``: FULL entered; ``FAULT``, ``INHIBITED``: those states entered.

Events in the first ``skip_s`` (0.5 s) are left out (the controller's start). Each one gets
its context from the episode at its start: TTC* as the controller sent it, gap, ego and lead
speed, relative acceleration, the true constant-acceleration TTC (Eq. 2 on the recorded
values) and the constant-speed TTC, what the human did in the next ``agree_window_s`` (2 s:
the strongest deceleration), and whether the human "agreed" (decelerated by at least
``agree_decel_mps2``, 2 m/s^2, in that window). Its length runs to the end of the state
(FCW: the warning off; a braking: the request inactive again) and its peak pressure over it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Final

import numpy as np

from aebd.icd import AebState
from aebd.physics.ttc import ttc_star
from hil_sim.naturalistic.episode import Episode
from hil_sim.naturalistic.shadow import TICK_S, ShadowRun

KINDS: Final = ("FCW", "PARTIAL", "FULL", "FAULT", "INHIBITED")
SKIP_S: Final = 0.5
AGREE_WINDOW_S: Final = 2.0
AGREE_DECEL_MPS2: Final = 2.0


@dataclass(frozen=True, slots=True)
class Event:
    episode: str
    kind: str
    t_s: float
    duration_s: float
    ttc_star_s: float
    gap_m: float
    ego_speed_mps: float
    lead_speed_mps: float
    rel_speed_mps: float
    rel_accel_mps2: float
    true_ttc_s: float
    const_speed_ttc_s: float
    human_min_accel_2s_mps2: float
    agreed: bool
    peak_pressure_mpa: float
    opening: bool  # the gap was opening (lead faster) at the start

    def row(self) -> dict[str, Any]:
        return asdict(self)


def _starts(run: ShadowRun, skip_s: float) -> dict[str, np.ndarray]:
    """Status indices where each kind of event starts."""
    st = run.state.astype(np.int16)
    prev = np.concatenate(([AebState.STANDBY], st[:-1]))
    fcw = run.fcw
    prev_fcw = np.concatenate(([False], fcw[:-1]))
    found = {
        "FCW": fcw & ~prev_fcw,
        "PARTIAL": (st == AebState.PARTIAL_RECOVERY) & (prev == AebState.STANDBY),
        "FULL": (st == AebState.FULL) & (prev != AebState.FULL),
        "FAULT": (st == AebState.FAULT) & (prev != AebState.FAULT),
        "INHIBITED": (st == AebState.INHIBITED) & (prev != AebState.INHIBITED),
    }
    keep = run.status_t_s >= skip_s
    return {k: np.flatnonzero(v & keep) for k, v in found.items()}


def _end_s(run: ShadowRun, kind: str, i: int) -> float:
    """When the event that started at status ``i`` ended (the run's end if it did not)."""
    if kind == "FCW":
        off = np.flatnonzero(~run.fcw[i:])
        j = i + int(off[0]) if off.size else run.fcw.size
        return float(run.status_t_s[j]) if j < run.status_t_s.size else float(run.t_s[-1])
    if kind in ("FAULT", "INHIBITED"):
        code = AebState[kind]
        off = np.flatnonzero(run.state[i:] != code)
        j = i + int(off[0]) if off.size else run.state.size
        return float(run.status_t_s[j]) if j < run.status_t_s.size else float(run.t_s[-1])
    k0 = round(float(run.status_t_s[i]) / TICK_S)
    off = np.flatnonzero(~run.active[k0:])
    k = k0 + int(off[0]) if off.size else run.active.size - 1
    return float(run.t_s[min(k, run.t_s.size - 1)])


def find_events(
    ep: Episode,
    run: ShadowRun,
    skip_s: float = SKIP_S,
    agree_window_s: float = AGREE_WINDOW_S,
    agree_decel_mps2: float = AGREE_DECEL_MPS2,
) -> list[Event]:
    """Every event of ``run`` with its context from ``ep``, in time order."""
    t_ep = ep.t_s - ep.t_s[0]
    events: list[Event] = []
    for kind, idx in _starts(run, skip_s).items():
        for i in idx:
            t = float(run.status_t_s[i])
            gap = float(np.interp(t, t_ep, ep.gap_m))
            v_e = float(np.interp(t, t_ep, ep.ego_speed_mps))
            v_l = float(np.interp(t, t_ep, ep.lead_speed_mps))
            a_rel = float(np.interp(t, t_ep, ep.lead_accel_mps2)) - float(
                np.interp(t, t_ep, ep.ego_accel_mps2)
            )
            window = (t_ep >= t) & (t_ep <= t + agree_window_s)
            a_min = float(ep.ego_accel_mps2[window].min()) if window.any() else math.nan
            end = _end_s(run, kind, int(i))
            k0, k1 = round(t / TICK_S), round(end / TICK_S) + 1
            events.append(
                Event(
                    ep.name,
                    kind,
                    round(t, 3),
                    round(end - t, 3),
                    float(run.ttc_s[i]),
                    gap,
                    v_e,
                    v_l,
                    v_l - v_e,
                    a_rel,
                    ttc_star(gap, v_l - v_e, a_rel),
                    ttc_star(gap, v_l - v_e, 0.0),
                    a_min,
                    bool(a_min <= -agree_decel_mps2),
                    float(run.pressure_mpa[k0:k1].max()) if k1 > k0 else 0.0,
                    v_l > v_e,
                )
            )
    events.sort(key=lambda e: (e.t_s, KINDS.index(e.kind)))
    return events


def summarize(ep: Episode, run: ShadowRun, events: list[Event]) -> dict[str, Any]:
    """One row per episode: its length, distance, the count of each kind (all and agreed),
    the time with a brake request active, the lowest TTC* the controller sent."""
    row: dict[str, Any] = {
        "episode": ep.name,
        "duration_s": round(ep.duration_s, 3),
        "distance_km": round(ep.distance_km, 4),
        "mean_ego_speed_mps": round(float(np.mean(ep.ego_speed_mps)), 3),
        "min_gap_m": round(float(ep.gap_m.min()), 3),
        "braking_s": round(float(np.count_nonzero(run.active)) * TICK_S, 3),
        "peak_pressure_mpa": round(float(run.pressure_mpa.max()), 3),
        "min_ttc_star_s": float(run.ttc_s.min()) if run.ttc_s.size else math.inf,
    }
    for kind in KINDS:
        mine = [e for e in events if e.kind == kind]
        row[f"n_{kind.lower()}"] = len(mine)
        row[f"n_{kind.lower()}_agreed"] = sum(e.agreed for e in mine)
    return row
