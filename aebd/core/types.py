"""Plain data crossing the boundary of the control core: inputs and outputs.

The enums and fault bits they carry are the bus contract's (:mod:`aebd.icd`).

The control core (:func:`aebd.core.step`) is a function of (params, state, inputs, now_s);
nothing here reads a clock or touches a bus.
"""

from __future__ import annotations

from dataclasses import dataclass

from aebd.icd import AebMode, AebState


@dataclass(frozen=True, slots=True, init=False)
class Inputs:
    """Decoded, validated sensor values for one control cycle (latest valid of each message).

    Relative quantities are lead minus ego (ICD). ``lead_sample_time_s`` is the time (on the
    same clock as ``now_s``) at which the radar values were received, so that the core can
    work with radars slower than the control loop. ``fault_flags`` are the receiver's
    :class:`~aebd.icd.FaultFlags`; the core goes to FAULT while any bit of
    :data:`~aebd.icd.FAULT_STATE_MASK` is set. ``lead_new_object``: the sample at
    ``lead_sample_time_s`` is of another object than the samples before it (a radar-track
    hand-over, docs/tracks.md): the lead-state estimator restarts from it, taking
    ``rel_accel_mps2`` as its first acceleration guess even where the radar reports none.
    ``lead_retracted``: the lead-consistency rule retracted a new lead with this sample (it
    went back to the track it had displaced, or vanished, within ``retract_window_s``:
    :mod:`aebd.core.lead_consistency`); a FULL then ends through the release.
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
    lead_new_object: bool = False
    lead_retracted: bool = False

    def __init__(
        self,
        lead_valid: bool,
        gap_m: float,
        rel_speed_mps: float,
        rel_accel_mps2: float,
        lead_sample_time_s: float,
        ego_speed_mps: float,
        ego_accel_mps2: float,
        brake_pressure_mpa: float,
        road_grade_pct: float,
        wheel_speeds_radps: tuple[float, float, float, float],
        drive_torque_nm: float,
        accel_pedal_pct: float,
        brake_pedal: bool,
        aeb_switch_on: bool,
        fault_flags: int = 0,
        lead_new_object: bool = False,
        lead_retracted: bool = False,
    ) -> None:
        object.__setattr__(self, "lead_valid", lead_valid)
        object.__setattr__(self, "gap_m", gap_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "rel_accel_mps2", rel_accel_mps2)
        object.__setattr__(self, "lead_sample_time_s", lead_sample_time_s)
        object.__setattr__(self, "ego_speed_mps", ego_speed_mps)
        object.__setattr__(self, "ego_accel_mps2", ego_accel_mps2)
        object.__setattr__(self, "brake_pressure_mpa", brake_pressure_mpa)
        object.__setattr__(self, "road_grade_pct", road_grade_pct)
        object.__setattr__(self, "wheel_speeds_radps", wheel_speeds_radps)
        object.__setattr__(self, "drive_torque_nm", drive_torque_nm)
        object.__setattr__(self, "accel_pedal_pct", accel_pedal_pct)
        object.__setattr__(self, "brake_pedal", brake_pedal)
        object.__setattr__(self, "aeb_switch_on", aeb_switch_on)
        object.__setattr__(self, "fault_flags", fault_flags)
        object.__setattr__(self, "lead_new_object", lead_new_object)
        object.__setattr__(self, "lead_retracted", lead_retracted)


@dataclass(frozen=True, slots=True, init=False)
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

    def __init__(
        self,
        pressure_req_mpa: float,
        brake_req_active: bool,
        mode: AebMode,
        state: AebState,
        ttc_star_s: float,
        fcw: bool,
        reason: str,
    ) -> None:
        object.__setattr__(self, "pressure_req_mpa", pressure_req_mpa)
        object.__setattr__(self, "brake_req_active", brake_req_active)
        object.__setattr__(self, "mode", mode)
        object.__setattr__(self, "state", state)
        object.__setattr__(self, "ttc_star_s", ttc_star_s)
        object.__setattr__(self, "fcw", fcw)
        object.__setattr__(self, "reason", reason)
