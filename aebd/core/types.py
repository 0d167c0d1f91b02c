"""Plain data crossing the boundary of the control core: inputs, outputs, enums, fault bits.

The control core (:func:`aebd.core.step`) is a function of (params, state, inputs, now_s);
nothing here reads a clock or touches a bus.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, IntFlag


class AebState(IntEnum):
    """AEB_STATUS.AEB_STATE (ICD)."""

    STANDBY = 0
    PARTIAL_RECOVERY = 1
    PARTIAL_RELEASE = 2
    FULL = 3
    INHIBITED = 4
    FAULT = 5


class AebMode(IntEnum):
    """AEB_BRAKE_CMD.AEB_MODE (ICD): which part of the algorithm produced the request."""

    NONE = 0
    RECOVERY = 1
    RELEASE = 2
    FULL = 3


class FaultFlags(IntFlag):
    """AEB_STATUS.FAULT_FLAGS bits (ICD)."""

    NONE = 0
    RADAR_STALE = 1 << 0
    WHEEL_SPEEDS_STALE = 1 << 1
    EGO_MOTION_STALE = 1 << 2
    POWERTRAIN_STALE = 1 << 3
    DRIVER_INPUT_STALE = 1 << 4
    MESSAGE_INVALID = 1 << 5
    IMPLAUSIBLE = 1 << 6
    IMPERSONATION = 1 << 7


#: Bits that put the state machine in FAULT (ICD: bits 0-2, 5, 6, 7).
FAULT_STATE_MASK = (
    FaultFlags.RADAR_STALE
    | FaultFlags.WHEEL_SPEEDS_STALE
    | FaultFlags.EGO_MOTION_STALE
    | FaultFlags.MESSAGE_INVALID
    | FaultFlags.IMPLAUSIBLE
    | FaultFlags.IMPERSONATION
)


@dataclass(frozen=True, slots=True)
class Inputs:
    """Decoded, validated sensor values for one control cycle (latest valid of each message).

    Relative quantities are lead minus ego (ICD). ``lead_sample_time_s`` is the time (on the
    same clock as ``now_s``) at which the radar values were received, so that the core can
    work with radars slower than the control loop. ``fault_flags`` are the receiver's
    :class:`FaultFlags`; the core goes to FAULT while any bit of ``FAULT_STATE_MASK`` is set.
    """

    lead_valid: bool
    gap_m: float
    rel_speed_mps: float
    rel_accel_mps2: float
    lead_sample_time_s: float
    ego_speed_mps: float
    ego_accel_mps2: float
    brake_pressure_mpa: float
    road_grade_pct: float
    wheel_speeds_radps: tuple[float, float, float, float]  # FL, FR, RL, RR
    drive_torque_nm: float
    accel_pedal_pct: float
    brake_pedal: bool
    aeb_switch_on: bool
    fault_flags: int = 0


@dataclass(frozen=True, slots=True)
class Outputs:
    """What one control cycle decides.

    ``ttc_star_s`` is ``math.inf`` when no collision is predicted. ``reason`` is a short
    machine-friendly text for the current state (``"ttc<ttc_brake"``, ``"driver_brake"``,
    ``"fault:radar_stale"``, ...), logged on every state change.
    """

    pressure_req_mpa: float
    brake_req_active: bool
    mode: AebMode
    state: AebState
    ttc_star_s: float
    fcw: bool
    reason: str
