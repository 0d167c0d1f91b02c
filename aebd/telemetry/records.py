"""The tap's records as JSON messages of the telemetry channels (:mod:`aebd.telemetry.schemas`).

Pure (no clock, no I/O, no third-party library): each function turns one record of
:class:`~aebd.telemetry.tap.TelemetryTap` into the payload of its channel. The same
channels go to the live server and to MCAP files (docs/see-it.md lists the fields).
"""

from __future__ import annotations

import math
from typing import Any

from aebd.core.tracks import (
    TrackSelectorParams,
    TrackSelectorState,
    path_curvature_pm,
    path_offset_m,
)
from aebd.core.types import Inputs, Outputs
from aebd.icd import TTC_STAR_MAX_S, fault_names
from aebd.runtime.events import FaultChange, StateChange


def _f(x: float) -> float | None:
    """A float for JSON: None for NaN or infinity (JSON has neither)."""
    return x if math.isfinite(x) else None


def cycle_message(t_s: float, inputs: Inputs, out: Outputs, flags: int) -> dict[str, Any]:
    ttc = out.ttc_star_s
    p_cmd = out.pressure_req_mpa if out.brake_req_active else 0.0
    return {
        "t_s": t_s,
        "state": out.state.name,
        "mode": out.mode.name,
        "ttc_star_s": _f(ttc),
        "ttc_star_capped_s": min(ttc, TTC_STAR_MAX_S) if ttc == ttc else TTC_STAR_MAX_S,
        "lead": {
            "valid": bool(inputs.lead_valid),
            "gap_m": _f(inputs.gap_m),
            "rel_speed_mps": _f(inputs.rel_speed_mps),
            "rel_accel_mps2": _f(inputs.rel_accel_mps2),
        },
        "ego": {"speed_mps": _f(inputs.ego_speed_mps), "accel_mps2": _f(inputs.ego_accel_mps2)},
        "command": {
            "brake_req_active": bool(out.brake_req_active),
            "pressure_req_mpa": _f(out.pressure_req_mpa),
            "p_cmd_mpa": _f(p_cmd),
            "mode": out.mode.name,
        },
        "fault_flags": int(flags),
        "faults": fault_names(flags),
        "fcw": bool(out.fcw),
        "reason": out.reason,
    }


def event_messages(
    t_s: float, prev_state: Any, out: Outputs, prev_flags: int, flags: int
) -> list[dict[str, Any]]:
    """A state change and/or a fault-flag change as the daemon's log lines put them."""
    msgs: list[dict[str, Any]] = []
    if prev_flags >= 0 and flags != prev_flags:
        fc = FaultChange(t_s, prev_flags, flags)
        msgs.append(
            {
                "t_s": t_s,
                "kind": "faults",
                "state": out.state.name,
                "previous": out.state.name,
                "fault_flags": flags,
                "text": fc.line(),
            }
        )
    if prev_state is not out.state:
        sc = StateChange(t_s, prev_state, out.state, out.ttc_star_s, out.reason, flags)
        msgs.append(
            {
                "t_s": t_s,
                "kind": "state",
                "state": out.state.name,
                "previous": prev_state.name if prev_state is not None else "START",
                "fault_flags": flags,
                "text": sc.line(),
            }
        )
    return msgs


def rates_message(
    t_s: float,
    counts: dict[str, dict[str, int]],
    counters: Any,
    dropped: int,
    previous: tuple[float, dict[str, dict[str, int]]] | None,
) -> dict[str, Any]:
    """Per message the receive rate since ``previous`` (the last rates record) and counts."""
    msgs = []
    for name, c in counts.items():
        rate = 0.0
        if previous is not None and t_s > previous[0]:
            before = previous[1].get(name, {}).get("frames_ok", 0)
            rate = (c.get("frames_ok", 0) - before) / (t_s - previous[0])
        msgs.append(
            {
                "name": name,
                "rate_hz": rate,
                "frames_ok": c.get("frames_ok", 0),
                "crc_errors": c.get("crc_errors", c.get("checksum_errors", 0)),
                "counter_errors": c.get("counter_errors", 0),
                "dlc_errors": c.get("dlc_errors", 0),
                "error_count": c.get("error_count", 0),
                "valid": bool(c.get("valid", 1)),
            }
        )
    return {
        "t_s": t_s,
        "messages": msgs,
        "cycles": int(getattr(counters, "cycles", 0)),
        "overruns": int(getattr(counters, "overruns", 0)),
        "core_errors": int(getattr(counters, "core_errors", 0)),
        "telemetry_dropped": dropped,
    }


def tracks_message(
    t_s: float,
    selection: Any,
    state: TrackSelectorState | None,
    ego_speed_mps: float,
    params: TrackSelectorParams | None = None,
) -> dict[str, Any]:
    """The selected track and every remembered one with its corridor verdict (the rules
    of :mod:`aebd.core.tracks`: in the corridor, confirmed, moving, reported this scan)."""
    p = params or TrackSelectorParams()
    tracks: list[dict[str, Any]] = []
    lead_id = int(selection.track_id)
    if state is not None:
        curvature_pm = path_curvature_pm(p, state.yaw_f_radps, ego_speed_mps)
        for m in state.memories:
            selected = m.track_id == lead_id and bool(selection.lead_valid)
            dy = m.lat_dist_m - path_offset_m(p, curvature_pm, m.long_dist_m)
            half = p.keep_half_width_m if selected else p.enter_half_width_m
            in_corridor = abs(dy) <= half and p.min_range_m <= m.long_dist_m <= p.max_range_m
            confirmed = m.hits >= p.confirm_samples
            moving = m.moving_hits >= p.moving_confirm_samples
            reported = m.last_t_s == state.t_s
            verdict = (
                "lead"
                if selected
                else "not reported"
                if not reported
                else "outside corridor"
                if not in_corridor
                else "unconfirmed"
                if not confirmed
                else "stationary"
                if not moving
                else "candidate"
            )
            tracks.append(
                {
                    "track_id": m.track_id,
                    "long_dist_m": _f(m.long_dist_m),
                    "lat_dist_m": _f(m.lat_dist_m),
                    "rel_speed_mps": _f(m.rel_speed_mps),
                    "path_dy_m": _f(dy),
                    "in_corridor": in_corridor,
                    "confirmed": confirmed,
                    "moving": moving,
                    "reported": reported,
                    "selected": selected,
                    "verdict": verdict,
                }
            )
    return {
        "t_s": t_s,
        "lead_valid": bool(selection.lead_valid),
        "lead_track_id": lead_id,
        "reason": str(selection.reason),
        "tracks": tracks,
    }


def can_message(
    t_s: float, arbitration_id: int, data: bytes, is_rx: bool, channel: str | None
) -> dict[str, Any]:
    return {
        "t_s": t_s,
        "id": arbitration_id,
        "data": data.hex(),
        "dir": "rx" if is_rx else "tx",
        "channel": channel or "",
    }
