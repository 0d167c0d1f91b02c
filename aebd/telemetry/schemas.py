"""The telemetry channels: topics and their JSON schemas (plain data, shared by aebd and
hil_sim; the messages are built by :mod:`aebd.telemetry.records`).

TTC* "no collision predicted" (``inf``) and any other non-finite float is ``null`` in JSON
(which has neither NaN nor infinity); ``ttc_star_capped_s`` (at most 25.5 s, AEB_STATUS's
range) is beside it for plots. ``t_s`` is the run's clock, and every message's MCAP or
WebSocket log time is ``round(t_s * 1e9)``.
"""

from __future__ import annotations

from typing import Any, Final

CYCLE_TOPIC: Final = "/aebd/cycle"
EVENTS_TOPIC: Final = "/aebd/events"
RATES_TOPIC: Final = "/aebd/rates"
TRACKS_TOPIC: Final = "/aebd/tracks"
CAN_TOPIC: Final = "/aebd/can"
TRUTH_TOPIC: Final = "/hil_sim/truth"

#: a float: null where it is NaN or infinite (JSON has neither)
_NUM: Final = {"type": ["number", "null"]}
_TIME: Final = {"type": "number"}
_INT: Final = {"type": "integer"}
_BOOL: Final = {"type": "boolean"}
_STR: Final = {"type": "string"}


def _obj(title: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props, "required": list(props)}


#: topic -> (schema name, JSON schema)
SCHEMAS: Final[dict[str, tuple[str, dict[str, Any]]]] = {
    CYCLE_TOPIC: (
        "aebd.Cycle",
        _obj(
            "aebd.Cycle",
            {
                "t_s": _TIME,
                "state": _STR,
                "mode": _STR,
                "ttc_star_s": _NUM,
                "ttc_star_capped_s": _NUM,
                "lead": _obj(
                    "aebd.Lead",
                    {"valid": _BOOL, "gap_m": _NUM, "rel_speed_mps": _NUM, "rel_accel_mps2": _NUM},
                ),
                "ego": _obj("aebd.Ego", {"speed_mps": _NUM, "accel_mps2": _NUM}),
                "command": _obj(
                    "aebd.Command",
                    {
                        "brake_req_active": _BOOL,
                        "pressure_req_mpa": _NUM,
                        "p_cmd_mpa": _NUM,
                        "mode": _STR,
                    },
                ),
                "fault_flags": _INT,
                "faults": _STR,
                "fcw": _BOOL,
                "reason": _STR,
            },
        ),
    ),
    EVENTS_TOPIC: (
        "aebd.Event",
        _obj(
            "aebd.Event",
            {
                "t_s": _TIME,
                "kind": {"type": "string", "enum": ["state", "faults"]},
                "state": _STR,
                "previous": _STR,
                "fault_flags": _INT,
                "text": _STR,
            },
        ),
    ),
    RATES_TOPIC: (
        "aebd.Rates",
        _obj(
            "aebd.Rates",
            {
                "t_s": _TIME,
                "messages": {
                    "type": "array",
                    "items": _obj(
                        "aebd.MessageRate",
                        {
                            "name": _STR,
                            "rate_hz": _NUM,
                            "frames_ok": _INT,
                            "crc_errors": _INT,
                            "counter_errors": _INT,
                            "dlc_errors": _INT,
                            "error_count": _INT,
                            "valid": _BOOL,
                        },
                    ),
                },
                "cycles": _INT,
                "overruns": _INT,
                "core_errors": _INT,
                "telemetry_dropped": _INT,
            },
        ),
    ),
    TRACKS_TOPIC: (
        "aebd.Tracks",
        _obj(
            "aebd.Tracks",
            {
                "t_s": _TIME,
                "lead_valid": _BOOL,
                "lead_track_id": _INT,
                "reason": _STR,
                "tracks": {
                    "type": "array",
                    "items": _obj(
                        "aebd.Track",
                        {
                            "track_id": _INT,
                            "long_dist_m": _NUM,
                            "lat_dist_m": _NUM,
                            "rel_speed_mps": _NUM,
                            "path_dy_m": _NUM,
                            "in_corridor": _BOOL,
                            "confirmed": _BOOL,
                            "moving": _BOOL,
                            "reported": _BOOL,
                            "selected": _BOOL,
                            "verdict": _STR,
                        },
                    ),
                },
            },
        ),
    ),
    CAN_TOPIC: (
        "aebd.CanFrame",
        _obj(
            "aebd.CanFrame",
            {"t_s": _TIME, "id": _INT, "data": _STR, "dir": _STR, "channel": _STR},
        ),
    ),
    TRUTH_TOPIC: (
        "hil_sim.Truth",
        _obj(
            "hil_sim.Truth",
            {
                "t_s": _TIME,
                "ego_speed_mps": _NUM,
                "ego_accel_mps2": _NUM,
                "lead_speed_mps": _NUM,
                "gap_m": _NUM,
                "rel_speed_mps": _NUM,
                "lead_visible": _BOOL,
                "pressure_mpa": _NUM,
                "pressure_cmd_mpa": _NUM,
            },
        ),
    ),
}

#: The channels aebd itself publishes live (the MCAP files add :data:`CAN_TOPIC`).
LIVE_TOPICS: Final = (CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC, TRACKS_TOPIC)


def log_time_ns(t_s: float) -> int:
    return max(0, round(t_s * 1e9))
