"""TTC* in the controller: the plain Eq. 1-2 (:mod:`aebd.physics.ttc`) and the stop-aware variant.

See :mod:`aebd.physics.ttc` for the plain formula; the stop-aware variant below lets each
vehicle stop at zero speed instead of extrapolating it backwards.
"""

from __future__ import annotations

import math

from aebd.physics.ttc import _ttc_unchecked, ttc_star

__all__ = ["_ttc_unchecked", "ttc_star", "ttc_star_stop_aware"]

_inf = math.inf
_sqrt = math.sqrt
_isfinite = math.isfinite


def _clamp_speed(speed_mps: float) -> float:
    return speed_mps if speed_mps > 0.0 else 0.0


def _stop_time_s(speed_mps: float, accel_mps2: float) -> float:
    """Time at which a vehicle moving at ``speed_mps >= 0`` stops; inf if it never does."""
    if accel_mps2 < 0.0:
        return speed_mps / -accel_mps2
    return _inf


def ttc_star_stop_aware(
    gap_m: float,
    rel_speed_mps: float,
    rel_accel_mps2: float,
    ego_speed_mps: float,
    ego_accel_mps2: float,
) -> float:
    """TTC* in s where each vehicle stops at zero speed instead of reversing.

    Lead absolute motion is ego + relative. Each vehicle keeps its constant acceleration
    until its speed reaches zero and then stands still; a vehicle with a non-positive speed
    and a non-positive acceleration is standing (negative speeds are clamped to zero: no
    vehicle is modelled as reversing). The time axis is split at the stop times; in each
    phase the gap is a quadratic, and the first phase with a root gives TTC*.
    Raises ``ValueError`` on a non-finite input.
    """
    values = (gap_m, rel_speed_mps, rel_accel_mps2, ego_speed_mps, ego_accel_mps2)
    if not all(_isfinite(x) for x in values):
        raise ValueError(f"ttc_star_stop_aware needs finite inputs, got {values!r}")
    if gap_m <= 0.0:
        return 0.0
    v_ego = _clamp_speed(ego_speed_mps)
    v_lead = _clamp_speed(ego_speed_mps + rel_speed_mps)
    a_ego = ego_accel_mps2
    a_lead = ego_accel_mps2 + rel_accel_mps2
    # The relative motion is used as given until somebody stops (no rounding from
    # recomputing lead - ego); it is recomputed from the absolute motions after a change.
    v_rel = rel_speed_mps
    a_rel = rel_accel_mps2
    if v_ego != ego_speed_mps or v_lead != ego_speed_mps + rel_speed_mps:
        v_rel = v_lead - v_ego
    if v_ego == 0.0 and a_ego <= 0.0:
        a_ego = 0.0
        a_rel = a_lead - a_ego
    if v_lead == 0.0 and a_lead <= 0.0:
        a_lead = 0.0
        a_rel = a_lead - a_ego
    stop_ego = _stop_time_s(v_ego, a_ego)
    stop_lead = _stop_time_s(v_lead, a_lead)
    breaks = sorted(t for t in (stop_ego, stop_lead) if t < _inf)
    t_k = 0.0
    s_k = gap_m
    for t_end in [*breaks, _inf]:
        root = _ttc_unchecked(s_k, v_rel, a_rel)
        if t_k + root <= t_end:
            return t_k + root
        # Advance every quantity to the end of the phase, then stop whoever stops there.
        dt = t_end - t_k
        s_k += v_rel * dt + 0.5 * a_rel * dt * dt
        v_ego = _clamp_speed(v_ego + a_ego * dt)
        v_lead = _clamp_speed(v_lead + a_lead * dt)
        if t_end >= stop_ego:
            v_ego, a_ego = 0.0, 0.0
        if t_end >= stop_lead:
            v_lead, a_lead = 0.0, 0.0
        v_rel = v_lead - v_ego
        a_rel = a_lead - a_ego
        t_k = t_end
        if s_k <= 0.0:  # touched exactly at the break (rounding)
            return t_k
    return _inf
