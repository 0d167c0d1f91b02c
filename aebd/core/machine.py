"""The zone state machine (Fig. 3, 5, 10) and the control step.

``step(params, state, inputs, now_s) -> (state, outputs)`` is pure: time comes in as
``now_s``, nothing is read from a clock or a bus, and no input makes it raise (bad inputs
are a FAULT with a reason). Plan and ramp timers compare elapsed time with a half-period
tolerance, so a 0.5 s plan at 2 ms lasts exactly 250 cycles.
"""

from __future__ import annotations

import math
from typing import Final

from aebd.core.activation import OPEN, Gate, activation_gate
from aebd.core.checks import fault_reason
from aebd.core.lead import (
    EMPTY_HISTORY,
    LeadExtrapolation,
    LeadHistory,
    add_sample,
    fit_lead,
    predicted_lead_accel_mps2,
)
from aebd.core.lead_estimator import NO_ESTIMATE, LeadEstimate, estimate_lead, track_ego
from aebd.core.params import ControllerParams
from aebd.core.profiles import Cubic, extrapolate, release_profile
from aebd.core.recovery import RecoveryPlan, command_mpa, plan_recovery
from aebd.core.state import ControllerState
from aebd.core.ttc import _ttc_unchecked, ttc_star_stop_aware
from aebd.core.types import Inputs, Outputs
from aebd.icd import AebMode, AebState
from aebd.physics.numeric import finite

_INF: Final = math.inf
_NAN: Final = math.nan
STANDBY: Final = AebState.STANDBY
RECOVERY: Final = AebState.PARTIAL_RECOVERY
RELEASE: Final = AebState.PARTIAL_RELEASE
FULL: Final = AebState.FULL
INHIBITED: Final = AebState.INHIBITED
FAULT: Final = AebState.FAULT
_BRAKING: Final = (RECOVERY, RELEASE, FULL)
#: Ego speed below which FULL ends when nothing is closing in (ICD speed resolution 0.01).
STANDSTILL_SPEED_MPS: Final = 0.1


def _ttc_now(params: ControllerParams, inputs: Inputs) -> float:
    if not inputs.lead_valid:
        return _INF
    if params.algorithm.stop_aware_ttc:
        return ttc_star_stop_aware(
            inputs.gap_m,
            inputs.rel_speed_mps,
            inputs.rel_accel_mps2,
            inputs.ego_speed_mps,
            inputs.ego_accel_mps2,
        )
    return _ttc_unchecked(inputs.gap_m, inputs.rel_speed_mps, inputs.rel_accel_mps2)


def _inhibit_reason(params: ControllerParams, inputs: Inputs, prev: AebState) -> str | None:
    """Why AEB is inhibited now (None: it is not). The brake pedal does not cancel FULL."""
    if not inputs.aeb_switch_on:
        return "switch_off"
    if inputs.accel_pedal_pct >= params.algorithm.accel_pedal_override_pct:
        return "accel_override"
    if inputs.brake_pedal and prev != FULL:
        return "driver_brake"
    return None


def _release_cubic(params: ControllerParams, start_mpa: float) -> Cubic:
    alg = params.algorithm
    if alg.pressure_profile == "step":
        return Cubic(0.0, 0.0, 0.0, 0.0, alg.release_time_s)
    return release_profile(max(start_mpa, 0.0), alg.release_time_s)


class _Tick:
    """Scratch values of one cycle (a plain object, never stored)."""

    __slots__ = (
        "drive_torque_nm",
        "drive_torque_rate_nmps",
        "fcw_allowed",
        "lead_accel",
        "mode",
        "p_cmd",
        "p_des",
        "plan",
        "ramp",
        "ramp_t0",
        "reason",
        "state",
    )

    def __init__(self) -> None:
        self.state = STANDBY
        self.reason = ""
        self.mode = AebMode.NONE
        self.p_des = 0.0
        self.p_cmd = 0.0
        self.plan: RecoveryPlan | None = None
        self.ramp: Cubic | None = None
        self.ramp_t0 = _NAN
        self.fcw_allowed = True
        self.lead_accel = _NAN  # the estimator's lead acceleration (nan: bypassed)
        self.drive_torque_nm = _NAN  # this cycle's (nan: a FAULT), and its rate
        self.drive_torque_rate_nmps = 0.0


def _eval_ramp(params: ControllerParams, k: _Tick, ramp: Cubic, t0_s: float, now_s: float) -> bool:
    """Apply the release cubic; False (and nothing set) once it has run out."""
    alg = params.algorithm
    tau = now_s - t0_s
    if tau >= ramp.duration_s - 0.5 * alg.control_period_s:
        return False
    tau = tau if tau > 0.0 else 0.0
    p, cmd = command_mpa(
        ramp,
        tau,
        alg.hydraulic_time_constant_s,
        alg.max_pressure_mpa,
        alg.pressure_profile == "step",
    )
    k.ramp, k.ramp_t0, k.p_des, k.p_cmd, k.mode = ramp, t0_s, p, cmd, AebMode.RELEASE
    return True


def _start_ramp(params: ControllerParams, st: ControllerState, k: _Tick, now_s: float) -> None:
    start, _ = _extrapolated(params, st, st.pressure_1_mpa, st.pressure_2_mpa, now_s)
    _eval_ramp(params, k, _release_cubic(params, start), now_s, now_s)


#: how far from control_period_s both of the last two steps may be for Eq. 11's grid form
_GRID_TOL_S: Final = 1e-6


def _extrapolated(
    params: ControllerParams, st: ControllerState, last: float, before_last: float, now_s: float
) -> tuple[float, float]:
    """(value at ``now_s``, rate) of a quantity from its values at the last two cycles (Eq.
    11-12's extrapolation), on the cycles' own times.

    On the 2 ms grid (both steps within 1 us of ``control_period_s``, or before the second
    cycle) this is Eq. 11 as written, ``2 P(t0 - dt) - P(t0 - 2 dt)`` with the rate
    ``(P(t0 - dt) - P(t0 - 2 dt)) / dt``, bit for bit what it always was. On irregular
    cycles (the event-triggered loop, issue 28) the rate is the difference over the time
    between the last two cycles and the value that rate carried on to ``now_s``.
    """
    period = params.algorithm.control_period_s
    step_1 = st.last_now_s - st.prev_now_s
    step_0 = now_s - st.last_now_s
    if not (step_1 > 0.0 and step_0 >= 0.0) or (
        abs(step_1 - period) <= _GRID_TOL_S and abs(step_0 - period) <= _GRID_TOL_S
    ):
        return extrapolate(last, before_last), (last - before_last) / period
    rate = (last - before_last) / step_1
    return last + rate * step_0, rate


def _eval_plan(params: ControllerParams, k: _Tick, plan: RecoveryPlan, now_s: float) -> None:
    alg = params.algorithm
    tau = now_s - plan.t0_s
    tau = tau if tau > 0.0 else 0.0
    offset = offset_rate = 0.0
    est = params.estimator
    if est.drive_torque_feedforward:
        # docs/algorithm.md 10.4, whatever the radar: the cubic shapes the net wheel torque
        # 4 G P - T_s, the drive torque actually on the bus replacing the t0 value held in
        # the plan.
        gain = params.vehicle.brake_torque_nm_per_mpa
        offset = (k.drive_torque_nm - plan.drive_torque_nm) / gain
        offset_rate = k.drive_torque_rate_nmps / gain
    p, cmd = command_mpa(
        plan.shaped,
        tau,
        alg.hydraulic_time_constant_s,
        alg.max_pressure_mpa,
        alg.pressure_profile == "step",
        offset,
        offset_rate,
    )
    k.plan, k.p_des, k.p_cmd, k.mode = plan, p, cmd, AebMode.RECOVERY
    k.state, k.reason = RECOVERY, "ttc<ttc_brake"


def _may_escalate(params: ControllerParams, inputs: Inputs, full_allowed: bool) -> bool:
    """Whether the partial_max rule may start FULL this cycle: the rule is on
    (``partial_max_decel_mps2`` > 0), the activation gate lets FULL start, and the ego is
    closing. Not closing (the relative speed positive, TTC* finite through the relative
    acceleration alone) is FULL's exit rule, so a FULL started there would end on the next
    cycle (docs/algorithm.md 10.7): the plan brakes instead."""
    return (
        params.estimator.partial_max_decel_mps2 > 0.0
        and full_allowed
        and (inputs.rel_speed_mps <= 0.0)
    )


def _beyond_partial(params: ControllerParams, plan: RecoveryPlan) -> bool:
    """Whether ``plan`` needs more than partial braking: its end pressure means more ego
    deceleration (``4 G P / (m r)``) than ``partial_max_decel_mps2``. Such a recovery is an
    emergency (section 2.3: "the partial braking ... could not perform a rapid enough
    recovery")."""
    veh = params.vehicle
    p_end = plan.pressure.value(plan.pressure.duration_s)
    decel = veh.brake_torque_nm_per_mpa * p_end / (veh.mass_kg * veh.rolling_radius_m)
    return decel > params.estimator.partial_max_decel_mps2


def _new_plan(
    params: ControllerParams,
    st: ControllerState,
    k: _Tick,
    inputs: Inputs,
    now_s: float,
    ttc_s: float,
    ttc_slope: float,
    history: LeadHistory,
    full_allowed: bool = True,
) -> None:
    """A new recovery plan (section 3, 10.3-10.4), or FULL where it needs more than partial
    braking (:func:`_beyond_partial`; ``full_allowed``: whether the activation gate lets
    FULL start)."""
    alg = params.algorithm
    if k.lead_accel == k.lead_accel:
        # Filtered path: the estimator's lead acceleration, held (its model); the start and
        # the jerk budget of docs/algorithm.md 10.4.
        a_l = k.lead_accel
        lo, hi = alg.lead_accel_min_mps2, alg.lead_accel_max_mps2
        a_l = lo if a_l < lo else (hi if a_l > hi else a_l)
        lead = LeadExtrapolation(a_l, 0.0, 0.0, lo, hi)
        p0, r0, max_rate = _plan_start(params, st, True, now_s)
    else:
        lead = fit_lead(
            history,
            now_s,
            alg.lead_accel_min_mps2,
            alg.lead_accel_max_mps2,
            inputs.ego_accel_mps2 + inputs.rel_accel_mps2,
            bounded=alg.bounded_lead_fit,
            braking_ramp=alg.lead_braking_ramp,
        )
        p0, r0, max_rate = _plan_start(params, st, False, now_s)
    plan = plan_recovery(
        params,
        now_s,
        ttc_s,
        ttc_slope,
        inputs.gap_m,
        inputs.rel_speed_mps,
        inputs.ego_speed_mps,
        lead,
        inputs.drive_torque_nm,
        inputs.road_grade_pct,
        p0,
        r0,
        max_rate,
    )
    if _may_escalate(params, inputs, full_allowed) and _beyond_partial(params, plan):
        _full(params, k)
        k.reason = "recovery>partial_max"
        return
    _eval_plan(params, k, plan, now_s)


def _plan_start(
    params: ControllerParams, st: ControllerState, filtered: bool, now_s: float
) -> tuple[float, float, float]:
    """(P(t0), P'(t0), the jerk budget as a pressure rate) of a new plan.

    Rate-continuous (default): Eq. 11's extrapolation of the desired pressure and its rate,
    so the command ``P + tau_h P'`` is continuous and the actual pressure's rate too (after
    FULL: its pressure, at rest); otherwise ``P'(t0) = 0`` and Eq. 11 on the command
    actually sent (filtered path) or on the desired pressure (the paper's). The budget
    ``j m r / (4 G)`` is the pressure rate of ``j`` m/s^3 on Table 1's car.
    """
    est = params.estimator
    if est.rate_continuous_plans:
        # FULL and STANDBY record the pressure the hydraulics build under their step
        # command (:func:`_hydraulic_pressure`), so this is the actual pressure's too
        p0, r0 = _extrapolated(params, st, st.pressure_1_mpa, st.pressure_2_mpa, now_s)
    elif filtered:
        p0, _ = _extrapolated(params, st, st.command_1_mpa, st.command_2_mpa, now_s)
        r0 = 0.0
    else:
        p0, _ = _extrapolated(params, st, st.pressure_1_mpa, st.pressure_2_mpa, now_s)
        r0 = 0.0
    veh = params.vehicle
    gain = veh.brake_torque_nm_per_mpa
    return p0, r0, est.partial_max_jerk_mps3 * veh.mass_kg * veh.rolling_radius_m / gain


def _full(params: ControllerParams, k: _Tick) -> None:
    p = params.algorithm.full_brake_pressure_mpa
    k.state, k.reason, k.mode, k.p_des, k.p_cmd = FULL, "ttc<ttc_emerg", AebMode.FULL, p, p


def _zones(
    params: ControllerParams,
    st: ControllerState,
    k: _Tick,
    inputs: Inputs,
    now_s: float,
    ttc_s: float,
    ttc_slope: float,
    history: LeadHistory,
    gate: Gate = OPEN,
) -> None:
    """Fig. 3/5/10 from the previous state (INHIBITED/FAULT already mapped back); a zone
    starts only where the activation gate lets it (:mod:`aebd.core.activation`)."""
    alg = params.algorithm
    prev = st.state
    half = 0.5 * alg.control_period_s
    emerg = ttc_s < alg.ttc_emerg_s and gate.full
    brake = ttc_s < alg.ttc_brake_s and gate.partial
    if prev in (INHIBITED, FAULT):
        prev = RELEASE if st.ramp is not None else STANDBY
    if prev == FULL:
        if inputs.lead_retracted:
            # The object FULL braked for proved inconsistent (docs/algorithm.md 5.1): FULL's
            # reason is gone, so it ends at once, through the release (below).
            exit_reason = "lead_retracted"
        elif not inputs.lead_valid:
            exit_reason = "no_lead"
        elif inputs.rel_speed_mps > 0.0:
            exit_reason = "rel_speed>0"
        elif inputs.ego_speed_mps <= STANDSTILL_SPEED_MPS and inputs.rel_speed_mps >= 0.0:
            # Both stopped (a lead braking to a stop faster than the ego can): the relative
            # speed can never become positive; hold no longer than the standstill.
            exit_reason = "standstill"
        else:
            _full(params, k)
            return
        # Step off (no release after full braking) and evaluate again as from STANDBY.
        if emerg:
            _full(params, k)
        elif brake:
            _new_plan(params, st, k, inputs, now_s, ttc_s, ttc_slope, history, gate.full)
        elif inputs.lead_retracted:  # the release, from FULL's pressure (a step: as it is)
            _eval_ramp(params, k, _release_cubic(params, st.pressure_1_mpa), now_s, now_s)
            k.state, k.reason = RELEASE, exit_reason
        else:
            k.state, k.reason = STANDBY, exit_reason
        return
    if emerg:
        _full(params, k)
        return
    if prev == RECOVERY and st.plan is not None:
        plan = st.plan
        if now_s - plan.t0_s < plan.pressure.duration_s - half:  # T, also when shaped
            _eval_plan(params, k, plan, now_s)
        elif brake:
            _new_plan(params, st, k, inputs, now_s, ttc_s, ttc_slope, history, gate.full)
        else:
            _start_ramp(params, st, k, now_s)
            k.state, k.reason = RELEASE, "recovered" if inputs.lead_valid else "no_lead"
        return
    if brake:
        _new_plan(params, st, k, inputs, now_s, ttc_s, ttc_slope, history, gate.full)
        return
    if prev == RELEASE and st.ramp is not None:
        if _eval_ramp(params, k, st.ramp, st.ramp_t0_s, now_s):
            k.state = RELEASE
            k.reason = st.reason if st.state == RELEASE else "release"
        else:
            k.state, k.reason = STANDBY, "released"
        return
    k.state = STANDBY
    k.reason = (
        st.reason if st.state == STANDBY else ("no_lead" if not inputs.lead_valid else "clear")
    )


def _override(
    params: ControllerParams,
    st: ControllerState,
    k: _Tick,
    now_s: float,
    state: AebState,
    reason: str,
) -> None:
    """INHIBITED/FAULT: never start braking; ramp out a braking in progress smoothly."""
    k.state, k.reason = state, reason
    if st.state in (RECOVERY, FULL):
        _start_ramp(params, st, k, now_s)
    elif st.ramp is not None:
        _eval_ramp(params, k, st.ramp, st.ramp_t0_s, now_s)


def step(
    params: ControllerParams, state: ControllerState, inputs: Inputs, now_s: float
) -> tuple[ControllerState, Outputs]:
    """One control cycle. Pure; never raises on any input (bad input -> FAULT with reason)."""
    try:
        return _step(params, state, inputs, now_s)
    except Exception as exc:  # the last line of defence: never raise
        return _internal_fault(params, state, now_s, f"fault:internal:{type(exc).__name__}")


def _internal_fault(
    params: ControllerParams, st: ControllerState, now_s: float, reason: str
) -> tuple[ControllerState, Outputs]:
    """A FAULT with zero command, used only if the core itself failed (a bug)."""
    last = now_s if isinstance(now_s, float) and finite(now_s) else st.last_now_s
    new = ControllerState(
        FAULT,
        reason,
        AebMode.NONE,
        last,
        _INF,
        _NAN,
        _INF,
        _NAN,
        EMPTY_HISTORY,
        0.0,
        0.0,
        None,
        None,
        _NAN,
        False,
        _NAN,
        NO_ESTIMATE,
        0.0,
        0.0,
    )
    del params
    return new, Outputs(0.0, False, AebMode.NONE, FAULT, _INF, False, reason)


def _step(
    params: ControllerParams, st: ControllerState, inputs: Inputs, now_s: float
) -> tuple[ControllerState, Outputs]:
    alg = params.algorithm
    k = _Tick()
    estimate = NO_ESTIMATE
    lead_inputs: Inputs | None = None
    gate = OPEN
    fault = fault_reason(inputs, now_s, st.last_now_s)
    if fault is not None:
        if fault == "fault:non_finite:now_s":
            return _internal_fault(params, st, now_s, fault)
        _override(params, st, k, now_s, FAULT, fault)
        ttc_s = _INF
        if fault == "fault:time_backwards":  # sample times from the old clock are useless
            ttc_rec = (_INF, _NAN, _INF, _NAN)
            history = EMPTY_HISTORY
        else:
            ttc_rec = (st.ttc_s, st.ttc_time_s, st.ttc_prev_s, st.ttc_prev_time_s)
            history = st.lead_history
        k.fcw_allowed = False
    else:
        k.drive_torque_nm = inputs.drive_torque_nm
        filtered = params.estimator.active
        if params.estimator.drive_torque_feedforward:  # its only reader
            k.drive_torque_rate_nmps = _drive_torque_rate(params, st, k.drive_torque_nm, now_s)
        if filtered and inputs.lead_valid:
            estimate, inputs = _estimated_inputs(params, st.estimate, inputs, now_s, k)
            lead_inputs = inputs
        elif filtered:  # no lead: the ego's odometry and accelerometer low-pass go on
            estimate = track_ego(
                params.estimator, st.estimate, now_s, inputs.ego_speed_mps, inputs.ego_accel_mps2
            )
        ttc_s = _ttc_now(params, inputs)
        # TTC* and lead-acceleration samples, one per new radar sample.
        if filtered:
            # The estimate is continuous in time: TTC* of "now"; the slope of the TTC profile
            # is taken over a window (two anchors, the older 1/2 to 1 window back) instead of
            # between two 2 ms samples, whose difference would be the filter's residual noise.
            history = EMPTY_HISTORY
            if not inputs.lead_valid:
                ttc_rec = (_INF, _NAN, _INF, _NAN)
            elif st.ttc_time_s == st.ttc_time_s and (
                now_s - st.ttc_time_s < 0.5 * params.estimator.slope_window_s
            ):
                ttc_rec = (st.ttc_s, st.ttc_time_s, st.ttc_prev_s, st.ttc_prev_time_s)
            else:
                ttc_rec = (ttc_s, now_s, st.ttc_s, st.ttc_time_s)
        elif inputs.lead_valid:
            t_sample = inputs.lead_sample_time_s
            if st.ttc_time_s == st.ttc_time_s and t_sample <= st.ttc_time_s:
                ttc_rec = (st.ttc_s, st.ttc_time_s, st.ttc_prev_s, st.ttc_prev_time_s)
                history = st.lead_history
            else:
                ttc_rec = (ttc_s, t_sample, st.ttc_s, st.ttc_time_s)
                history = add_sample(
                    st.lead_history,
                    t_sample,
                    inputs.ego_accel_mps2 + inputs.rel_accel_mps2,
                    alg.lead_history_s,
                )
        else:
            ttc_rec = (_INF, _NAN, _INF, _NAN)
            history = EMPTY_HISTORY
        if params.activation.enabled:
            gate = _gate(params, st, inputs, history)
        inhibit = _inhibit_reason(params, inputs, st.state)
        if inhibit is not None:
            _override(params, st, k, now_s, INHIBITED, inhibit)
        else:
            if filtered:
                if params.estimator.slope_window_s > 0.0:
                    slope = _ttc_slope(alg.ttc_max_s, (ttc_s, now_s, ttc_rec[2], ttc_rec[3]))
                else:  # along the model: both accelerations held (P'(0) = 0)
                    slope = -1.0 if ttc_s < _INF else 0.0
            else:
                slope = _ttc_slope(alg.ttc_max_s, ttc_rec)
            _zones(params, st, k, inputs, now_s, ttc_s, slope, history, gate)
    fcw, fcw_since, fcw_cond_since = (
        _fcw(params, st, k.state, ttc_s, gate, now_s) if k.fcw_allowed else (False, _NAN, _NAN)
    )
    if params.estimator.rate_continuous_plans and (
        k.state == FULL or (k.state == STANDBY and k.mode == AebMode.NONE)
    ):
        k.p_des = _hydraulic_pressure(params, st, k.p_cmd, now_s)
    mode = k.mode
    new = ControllerState(
        k.state,
        k.reason,
        mode,
        now_s,
        ttc_rec[0],
        ttc_rec[1],
        ttc_rec[2],
        ttc_rec[3],
        history,
        k.p_des,
        st.pressure_1_mpa,
        k.plan,
        k.ramp,
        k.ramp_t0,
        fcw,
        fcw_since,
        estimate,
        k.p_cmd,
        st.command_1_mpa,
        k.drive_torque_nm,
        k.drive_torque_rate_nmps,
        lead_inputs,
        st.last_now_s,
        fcw_cond_since,
    )
    out = Outputs(k.p_cmd, mode != AebMode.NONE, mode, k.state, ttc_s, fcw, k.reason)
    return new, out


def _fcw(
    params: ControllerParams,
    st: ControllerState,
    state: AebState,
    ttc_s: float,
    gate: Gate,
    now_s: float,
) -> tuple[bool, float, float]:
    """The forward collision warning (where the cycle allows one): (on, since when it is
    on, since when its test has held). On for TTC* below ttc_fcw with the gate's warning
    test, once that has held ``fcw_confirm_s`` (the gate on only), or while braking because
    of TTC*; then held for ``fcw_min_on_s``."""
    alg = params.algorithm
    half = 0.5 * alg.control_period_s
    cond_since = _NAN
    warn = ttc_s < alg.ttc_fcw_s and gate.fcw
    if warn:
        since = st.fcw_cond_since_s
        cond_since = since if since == since else now_s
        act = params.activation
        confirm = act.fcw_confirm_s if act.enabled else 0.0  # the seed's: at once
        warn = confirm <= 0.0 or now_s - cond_since >= confirm - half
    if warn or state in (RECOVERY, FULL):
        return True, (st.fcw_since_s if st.fcw else now_s), cond_since
    if st.fcw and now_s - st.fcw_since_s < alg.fcw_min_on_s - half:
        return True, st.fcw_since_s, cond_since
    return False, _NAN, cond_since


def _gate(
    params: ControllerParams, st: ControllerState, inputs: Inputs, history: LeadHistory
) -> Gate:
    """The activation gate (docs/algorithm.md 11). The braking zones decide on the lead's
    predicted motion, the premise of the plan a start commits to for its period: a braking
    ramp in progress goes on for as long again (:func:`predicted_lead_accel_mps2`, the
    raw-sample path's history; on the filtered path the estimate's acceleration, held). The
    warning commits to nothing (any later cycle may still warn): the present acceleration.
    aebd's own braking: a braking state, or its pressure still on the brakes after FULL's
    step off (the desired actual pressure of 10.7)."""
    a_l = inputs.ego_accel_mps2 + inputs.rel_accel_mps2
    a_pred = a_l
    if params.activation.predicted_lead:
        a_pred = predicted_lead_accel_mps2(history, a_l, params.algorithm.lead_accel_min_mps2)
    return activation_gate(
        params.activation,
        inputs.lead_valid,
        inputs.gap_m,
        inputs.rel_speed_mps,
        inputs.rel_accel_mps2 + (a_pred - a_l),
        inputs.ego_speed_mps,
        inputs.ego_accel_mps2,
        st.state in _BRAKING or st.pressure_1_mpa > 0.0,
        inputs.rel_accel_mps2,
    )


def _hydraulic_pressure(
    params: ControllerParams, st: ControllerState, command_mpa: float, now_s: float
) -> float:
    """The actual pressure under a step command (FULL's 12 MPa, STANDBY's 0) as the plans
    model the brakes (first-order lag ``hydraulic_time_constant_s``), from the last cycle's
    desired actual pressure: what a plan made next starts from, at its rate (docs/algorithm.md
    10.7). Below 1 kPa of the command it is the command."""
    p1 = st.pressure_1_mpa
    dt = now_s - st.last_now_s
    tau = params.algorithm.hydraulic_time_constant_s
    if not (p1 == p1 and dt > 0.0 and tau > 0.0):
        return command_mpa
    p = command_mpa + (p1 - command_mpa) * math.exp(-dt / tau)
    return command_mpa if abs(p - command_mpa) < 1e-3 else p


def _drive_torque_rate(
    params: ControllerParams, st: ControllerState, drive_torque_nm: float, now_s: float
) -> float:
    """The drive torque's rate (N m/s), through a first-order low-pass of
    ``drive_torque_rate_filter_s``: the bus's 1 N m resolution over a 2 ms cycle is 500 N m/s
    of rate noise (0.03 MPa of feed-forward command), 0 with no previous value."""
    dt = now_s - st.last_now_s
    diff = drive_torque_nm - st.drive_torque_1_nm
    if not (dt > 0.0 and diff == diff and -_INF < diff < _INF):
        return 0.0
    tau = params.estimator.drive_torque_rate_filter_s
    alpha = dt / (tau + dt)
    return st.drive_torque_rate_nmps + alpha * (diff / dt - st.drive_torque_rate_nmps)


def _estimated_inputs(
    params: ControllerParams, est: LeadEstimate, inputs: Inputs, now_s: float, k: _Tick
) -> tuple[LeadEstimate, Inputs]:
    """The estimator's cycle; the inputs with the lead replaced by its estimate at now."""
    est, lead = estimate_lead(
        params.estimator,
        est,
        now_s,
        inputs.gap_m,
        inputs.rel_speed_mps,
        inputs.rel_accel_mps2,
        inputs.lead_sample_time_s,
        inputs.ego_speed_mps,
        inputs.ego_accel_mps2,
        inputs.lead_new_object,
    )
    k.lead_accel = lead.lead_accel_mps2
    i = inputs
    return est, Inputs(
        True,
        lead.gap_m,
        lead.rel_speed_mps,
        lead.rel_accel_mps2,
        now_s,
        i.ego_speed_mps,
        i.ego_accel_mps2,
        i.brake_pressure_mpa,
        i.road_grade_pct,
        i.wheel_speeds_radps,
        i.drive_torque_nm,
        i.accel_pedal_pct,
        i.brake_pedal,
        i.aeb_switch_on,
        i.fault_flags,
        False,
        i.lead_retracted,
    )


def _ttc_slope(ttc_max_s: float, rec: tuple[float, float, float, float]) -> float:
    """(TTC*(t0) - TTC*(t_prev)) / (t0 - t_prev) over the last two radar samples.

    Both samples are clamped to ``ttc_max_s`` first (an infinite TTC* is "at least
    ttc_max_s"); no previous sample gives a zero slope.
    """
    ttc, t, ttc_prev, t_prev = rec
    if not (t == t and t_prev == t_prev) or t <= t_prev:
        return 0.0
    a = ttc if ttc < ttc_max_s else ttc_max_s
    b = ttc_prev if ttc_prev < ttc_max_s else ttc_max_s
    return (a - b) / (t - t_prev)
