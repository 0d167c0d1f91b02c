"""The JSON report of one run: safety, comfort, timing figures and expectations.

Jerk: the ego's chassis acceleration (sampled every 2 ms; not the accelerometer of EGO_MOTION,
which also carries the pitch's tilt: peak deceleration and jerk are the car's) is low-pass
filtered with a zero-phase 2nd-order Butterworth at ``JERK_CUTOFF_HZ`` (10 Hz, ISO 2631's
comfort band ends well below) and then differentiated by central differences; peak and RMS
are over the samples where the ego moves faster than ``JERK_MIN_SPEED_MPS`` (1 m/s), so that
the stop of a locked-wheel emergency stop (deceleration to zero within a tick) does not
mask the braking's own jerk. States come from AEB_STATUS (held until the next one), zones from the
AEB_MODE of the command in effect at each tick.

Comfort of the command (issue 15): ``pressure_rate_reversals`` counts the turning points of
the commanded pressure, a move of more than ``REVERSAL_BAND_MPA`` against the current
direction being one reversal (a dead band: the 0.01 MPa quantum of AEB_BRAKE_CMD and
sub-band wiggles do not count); a braking that rises then releases has one.
``peak_partial_pressure_rate_mpaps`` is the largest rate of change of the command over
``RATE_WINDOW_TICKS`` (50 ms: the 0.01 MPa quantum of AEB_BRAKE_CMD makes a tick-to-tick
rate 0 or 5 MPa/s) outside FULL (a step by design: windows touching a FULL tick are
excluded).

The mechanism of partial braking (issue 26), not its label: ``partial_first_pressure_s`` is
the time from the first PARTIAL_RECOVERY status to the first nonzero partial command (mode
RECOVERY or RELEASE) before FULL (None: partial braking commanded nothing before FULL or the
run's end); ``pressure_at_full_mpa`` the actual brake pressure on the tick FULL starts (what
partial braking built; FULL's step acts from the next); ``partial_pressure_share`` the share
of the ticks in PARTIAL_RECOVERY whose command is nonzero.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.signal import butter, filtfilt

from aebd.codec import AebStatus
from aebd.icd import AebMode, AebState
from aebd.physics.ttc import ttc_star
from hil_sim.runlog import RunLog
from hil_sim.scenario import TICK_S, Expectations, Scenario
from hil_sim.simulation import Simulation
from hil_sim.trace import Trace

JERK_CUTOFF_HZ = 10.0
JERK_MIN_SPEED_MPS = 1.0
TTC_CAP_S = 25.5  # as AEB_STATUS: 25.5 means no collision predicted or at least 25.5 s
FULL = int(AebMode.FULL)
TTC_AFTER_FULL_S = 1.0  # window after the release of FULL for the TTC* dip
REVERSAL_BAND_MPA = 0.02
RATE_WINDOW_TICKS = 25


def jerk_mps3(accel_mps2: np.ndarray, dt_s: float = TICK_S) -> np.ndarray:
    """Filtered jerk (see the module docstring); zeros for fewer than 16 samples."""
    if accel_mps2.size < 16:
        return np.zeros_like(accel_mps2)
    b, a = butter(2, JERK_CUTOFF_HZ, fs=1.0 / dt_s)
    smooth = filtfilt(b, a, accel_mps2, padlen=min(3 * max(len(a), len(b)), accel_mps2.size - 1))
    return np.asarray(np.gradient(smooth, dt_s))


def pressure_rate_reversals(pressure_mpa: np.ndarray, band_mpa: float = REVERSAL_BAND_MPA) -> int:
    """Turning points of a pressure trace with a dead band (see the module docstring)."""
    values = pressure_mpa.tolist()
    if not values:
        return 0
    direction = 0
    count = 0
    hi = lo = values[0]
    for x in values:
        if direction == 0:
            if x - lo > band_mpa:
                direction, hi = 1, x
            elif hi - x > band_mpa:
                direction, lo = -1, x
            else:
                hi, lo = max(hi, x), min(lo, x)
        elif direction == 1:
            if x > hi:
                hi = x
            elif hi - x > band_mpa:
                count += 1
                direction, lo = -1, x
        elif x < lo:
            lo = x
        elif x - lo > band_mpa:
            count += 1
            direction, hi = 1, x
    return count


def peak_partial_pressure_rate_mpaps(
    pressure_mpa: np.ndarray, mode: np.ndarray, dt_s: float = TICK_S
) -> float:
    """Largest |dP/dt| of the command over windows of ``RATE_WINDOW_TICKS`` without FULL."""
    w = RATE_WINDOW_TICKS
    if pressure_mpa.size <= w:
        return 0.0
    full = (mode == FULL).astype(int)
    touched = np.convolve(full, np.ones(w + 1, dtype=int), mode="valid") > 0
    rate = np.abs(pressure_mpa[w:] - pressure_mpa[:-w]) / (w * dt_s)
    ok = ~touched
    return float(rate[ok].max()) if ok.any() else 0.0


def partial_mechanism(
    t: np.ndarray,
    states: np.ndarray,
    mode: np.ndarray,
    active: np.ndarray,
    p_cmd: np.ndarray,
    p_act: np.ndarray,
) -> tuple[float | None, float | None, float | None]:
    """(partial_first_pressure_s, pressure_at_full_mpa, partial_pressure_share): see the
    module docstring."""
    recovery = states == int(AebState.PARTIAL_RECOVERY)
    pressing = active & (p_cmd > 0.0)
    full = (mode == FULL) & active
    k_full = int(np.flatnonzero(full)[0]) if full.any() else t.size
    at_full = float(p_act[k_full]) if k_full < t.size else None
    if not recovery.any():
        return None, at_full, None
    k0 = int(np.flatnonzero(recovery)[0])
    partial_modes = (mode == int(AebMode.RECOVERY)) | (mode == int(AebMode.RELEASE))
    window = np.flatnonzero(pressing[k0:k_full] & partial_modes[k0:k_full])
    first = float(t[k0 + int(window[0])] - t[k0]) if window.size else None
    share = float(np.count_nonzero(recovery & pressing)) / float(np.count_nonzero(recovery))
    return first, at_full, share


def state_per_tick(n_ticks: int, log: RunLog) -> np.ndarray:
    """AEB_STATE at every tick, holding each AEB_STATUS until the next (-1 before the first)."""
    out = np.full(n_ticks, -1, dtype=int)
    for k, st in zip(log.status_ticks, log.statuses, strict=True):
        if 0 <= k < n_ticks:
            out[k:] = int(st.state)
    return out


def _first(mask: np.ndarray, t: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def _round(x: float | None, nd: int = 4) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), nd)


def _sequence(states: np.ndarray, t: np.ndarray) -> list[tuple[float, str]]:
    seq: list[tuple[float, str]] = []
    prev = -2
    for k in np.flatnonzero(np.diff(states, prepend=-2) != 0):
        s = int(states[k])
        if s != prev and s >= 0:
            seq.append((round(float(t[k]), 3), AebState(s).name))
        prev = s
    return seq


def _overruns(statuses: list[AebStatus]) -> int:
    total = 0
    prev: int | None = None
    for st in statuses:
        if prev is not None:
            total += (st.cycle_overruns - prev) % 256
        prev = st.cycle_overruns
    return total


def _ttc_after_full(
    ttc: np.ndarray, t: np.ndarray, full_end_s: float | None
) -> tuple[float | None, float | None]:
    """(smallest TTC*, its time) within ``TTC_AFTER_FULL_S`` after FULL was released: the
    paper's "TTC* decreased and then increased again" after full braking (Fig. 12 (b))."""
    if full_end_s is None:
        return None, None
    window = (t >= full_end_s) & (t <= full_end_s + TTC_AFTER_FULL_S)
    if not window.any():
        return None, None
    k = int(np.flatnonzero(window)[np.argmin(ttc[window])])
    if not math.isfinite(float(ttc[k])):
        return None, None
    return min(float(ttc[k]), TTC_CAP_S), float(t[k])


def check_expectations(exp: Expectations, rep: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each stated expectation: expected, actual, met."""
    out: dict[str, dict[str, Any]] = {}
    seen = set(rep["states_seen"])
    if exp.collision is not None:
        out["collision"] = {
            "expected": exp.collision,
            "actual": rep["collision"],
            "met": rep["collision"] == exp.collision,
        }
    if exp.max_state is not None:
        order = [s for s in ("STANDBY", "PARTIAL_RECOVERY", "PARTIAL_RELEASE", "FULL")]
        reached = [order.index(s) for s in seen if s in order]
        top = order[max(reached)] if reached else "STANDBY"
        out["max_state"] = {
            "expected": exp.max_state,
            "actual": top,
            "met": order.index(top) <= order.index(exp.max_state),
        }
    if exp.states_seen:
        missing = [s for s in exp.states_seen if s not in seen]
        out["states_seen"] = {
            "expected": list(exp.states_seen),
            "actual": sorted(seen),
            "met": not missing,
        }
    if exp.states_not_seen:
        bad = [s for s in exp.states_not_seen if s in seen]
        out["states_not_seen"] = {
            "expected": list(exp.states_not_seen),
            "actual": sorted(seen),
            "met": not bad,
        }
    if exp.no_braking is not None:
        braked = rep["first_brake_request_s"] is not None
        out["no_braking"] = {
            "expected": exp.no_braking,
            "actual": not braked,
            "met": (not braked) == exp.no_braking,
        }
    if exp.fault_flags_seen is not None:
        got = rep["fault_flags_seen"]
        out["fault_flags_seen"] = {
            "expected": exp.fault_flags_seen,
            "actual": got,
            "met": (got & exp.fault_flags_seen) == exp.fault_flags_seen,
        }
    if exp.min_gap_m is not None:
        out["min_gap_m"] = {
            "expected": exp.min_gap_m,
            "actual": rep["min_gap_m"],
            "met": rep["min_gap_m"] is not None and rep["min_gap_m"] >= exp.min_gap_m,
        }
    return out


def arrays(trace: Trace) -> dict[str, np.ndarray]:
    return {
        name: np.asarray(getattr(trace, name), dtype=float) for name in trace.__dataclass_fields__
    }


def build_report(sim: Simulation, log: RunLog, include_hex: bool = True) -> dict[str, Any]:
    sc: Scenario = sim.scenario
    a = arrays(sim.trace)
    t = a["t_s"]
    n = t.size
    visible = a["lead_visible"] > 0.5
    rel_v = a["lead_speed_mps"] - a["ego_speed_mps"]
    rel_a = a["lead_accel_mps2"] - a["ego_accel_mps2"]
    ttc = np.array(
        [
            ttc_star(g, v, acc) if vis else math.inf
            for g, v, acc, vis in zip(a["gap_m"], rel_v, rel_a, visible, strict=True)
        ]
    )
    states = state_per_tick(n, log)
    mode = a["mode"].astype(int)
    active = a["req_active"] > 0.5
    full = (mode == FULL) & active
    jerk_all = jerk_mps3(a["ego_accel_mps2"])
    jerk = jerk_all[a["ego_speed_mps"] > JERK_MIN_SPEED_MPS]
    first_brake = _first(active & (a["pressure_cmd_mpa"] > 0.0), t)
    if first_brake is None:
        first_brake = _first(active, t)
    first_full = _first(full, t)
    full_end: float | None = None
    gap_lost: float | None = None
    if first_full is not None:
        k0 = int(np.flatnonzero(full)[0])
        after = np.flatnonzero(~full[k0:])
        k1 = k0 + int(after[0]) if after.size else n
        full_end = float(t[k1]) if k1 < n else None
        gap_lost = float(a["gap_m"][k0] - a["gap_m"][k0 : max(k1, k0 + 1)].min())
    ttc_min_after, ttc_min_after_at = _ttc_after_full(ttc, t, full_end)
    partial_ticks = [
        k
        for k, st in zip(log.status_ticks, log.statuses, strict=True)
        if st.state == int(AebState.PARTIAL_RECOVERY)
    ]
    first_partial = partial_ticks[0] * TICK_S if partial_ticks else None
    fcw_ticks = [k for k, st in zip(log.status_ticks, log.statuses, strict=True) if st.fcw]
    first_fcw = fcw_ticks[0] * TICK_S if fcw_ticks else None
    flags = 0
    for st in log.statuses:
        flags |= int(st.fault_flags)
    reported_ttc = [st.ttc_star_s for st in log.statuses]
    zones = {
        m.name: round(float(np.count_nonzero((mode == int(m)) & (active | (m == 0)))) * TICK_S, 3)
        for m in AebMode
    }
    in_state = {
        s.name: round(float(np.count_nonzero(states == int(s))) * TICK_S, 3) for s in AebState
    }
    seq = _sequence(states, t)
    gap_vis = a["gap_m"][visible]
    first_pressure, at_full, share = partial_mechanism(
        t, states, mode, active, a["pressure_cmd_mpa"], a["pressure_mpa"]
    )
    rep: dict[str, Any] = {
        "scenario": sc.name,
        "description": sc.description,
        "mode": log.mode,
        "abs_enabled": sc.plant.abs.enabled,
        "suspension_enabled": sc.plant.suspension.enabled,
        "bus": log.bus,
        "ticks": int(n),
        "duration_s": round(n * TICK_S, 3),
        "completed": log.error is None and (sim.collision or sim.tick >= sc.n_ticks),
        "error": log.error,
        "collision": bool(sim.collision),
        "impact_speed_mps": round(sim.impact_speed_mps, 3) if sim.collision else 0.0,
        "min_gap_m": _round(float(gap_vis.min())) if gap_vis.size else None,
        "min_ttc_star_s": _round(min(float(ttc.min()), TTC_CAP_S)) if n else None,
        "min_ttc_star_reported_s": _round(min(reported_ttc)) if reported_ttc else None,
        "first_fcw_s": _round(first_fcw),
        "fcw_lead_time_before_full_s": _round(first_full - first_fcw)
        if first_full is not None and first_fcw is not None
        else None,
        "first_partial_s": _round(first_partial),
        "first_brake_request_s": _round(first_brake),
        "first_full_s": _round(first_full),
        "full_after_partial_s": _round(first_full - first_partial)
        if first_full is not None and first_partial is not None
        else None,
        "partial_first_pressure_s": _round(first_pressure),
        "pressure_at_full_mpa": _round(at_full),
        "partial_pressure_share": _round(share),
        "full_release_s": _round(full_end),
        "gap_lost_full_m": _round(gap_lost),
        "ttc_min_after_full_s": _round(ttc_min_after),
        "ttc_min_after_full_at_s": _round(ttc_min_after_at),
        "states_seen": sorted({name for _, name in seq}),
        "state_sequence": seq,
        "time_in_zone_s": zones,
        "time_in_state_s": in_state,
        "peak_decel_mps2": _round(float(-a["ego_accel_mps2"].min())) if n else None,
        "lead_peak_decel_mps2": _round(float(-a["lead_accel_mps2"].min())) if n else None,
        "peak_jerk_mps3": _round(float(np.abs(jerk).max())) if jerk.size else None,
        "rms_jerk_mps3": _round(float(np.sqrt(np.mean(jerk * jerk)))) if jerk.size else None,
        "peak_pressure_cmd_mpa": _round(float(a["pressure_cmd_mpa"].max())) if n else None,
        "pressure_rate_reversals": pressure_rate_reversals(a["pressure_cmd_mpa"]) if n else 0,
        "peak_partial_pressure_rate_mpaps": _round(
            peak_partial_pressure_rate_mpaps(a["pressure_cmd_mpa"], mode)
        )
        if n
        else None,
        "peak_pressure_mpa": _round(float(a["pressure_mpa"].max())) if n else None,
        "final_ego_speed_mps": _round(float(a["ego_speed_mps"][-1])) if n else None,
        "cycle_overruns": _overruns(log.statuses),
        "fault_flags_seen": flags,
        "statuses_received": len(log.statuses),
        "clock_retries": log.clock_retries,
        "startup_s": round(log.startup_s, 3),
        "startup_retries": log.startup_retries,
        "duplicate_cmds": log.duplicate_cmds,
        "bad_frames": log.bad_frames,
        "missed_cmds": log.missed_cmds,
        "faults_injected": sim.faults.injected,
        "wall_s": round(log.wall_s, 3),
        "x_realtime": round(n * TICK_S / log.wall_s, 2) if log.wall_s > 0 else None,
        "brake_cmd_count": len(log.cmd_hex),
        "brake_cmd_sha256": log.cmd_sha256(),
    }
    rep["expectations"] = check_expectations(sc.expect, rep)
    rep["expectations_met"] = rep["completed"] and all(
        e["met"] for e in rep["expectations"].values()
    )
    if include_hex:
        rep["brake_cmd_hex"] = log.cmd_hex
    return rep


def summary_line(rep: dict[str, Any]) -> str:
    exp = (
        "met"
        if rep["expectations_met"]
        else "NOT met: " + ", ".join(k for k, e in rep["expectations"].items() if not e["met"])
    )
    states = ">".join(n for _, n in rep["state_sequence"])
    return (
        f"{rep['scenario']}: collision={'yes' if rep['collision'] else 'no'} "
        f"min_gap={rep['min_gap_m']} m first_brake={rep['first_brake_request_s']} s "
        f"full={rep['first_full_s']} s peak_decel={rep['peak_decel_mps2']} m/s^2 "
        f"peak_jerk={rep['peak_jerk_mps3']} m/s^3 states={states} "
        f"expectations {exp}" + (f" ERROR: {rep['error']}" if rep["error"] else "")
    )
