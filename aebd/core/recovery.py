"""Recovery braking plan (section 2.2): TTC profile -> ego motion -> force -> slip -> pressure.

Computed once at the plan start t0 and then only evaluated. Conventions (see
``docs/algorithm.md`` for the derivation):

- ``F_total = m a_E + D_a(v_E) + m g sin(theta)`` is the forward-positive road force on all
  four tyres (Eq. 5); the braking force is ``-F_total``. Rolling resistance is a wheel
  torque (Eq. 8), not a term of Eq. 4.
- Eq. 7-8 per wheel, integrated over the plan and summed over the four wheels (equal pressure):
  ``4 G int P dt = sum_w I (omega_w(t0) - omega_w(t0+T)) + int (T_s - T_rr - r F_total) dt``.
  (The paper's Eq. 11 writes ``I (omega(t0+T) - omega(t0))``: a sign slip.)
- The cubic is the desired *actual* pressure; the command adds the first-order hydraulic
  lag compensation ``tau_h dP/dt`` and is clamped to ``[0, max_pressure_mpa]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from aebd.core.ego_plan import EgoPlan, plan_ego
from aebd.core.lead import LeadExtrapolation
from aebd.core.params import ControllerParams
from aebd.core.profiles import Cubic, budgeted_profile, peak_slope, pressure_profile, ttc_profile
from aebd.physics.loads import axle_loads_n, drag_force_n, grade_angle_rad
from aebd.physics.tyre import slip_for_braking_force

#: A plan shaped by the jerk budget that starts braking from rest starts at this share of
#: the budget's pressure rate (a jerk step of half the budget instead of the stretched
#: cubic's slow start; docs/algorithm.md 10.6 gives the figures for 0, 1/2 and 3/4).
BUDGET_START_RATE_RATIO: Final = 0.5


@dataclass(frozen=True, slots=True, init=False)
class RecoveryPlan:
    """One recovery plan: ``pressure`` is the desired actual pressure P(tau) in MPa."""

    t0_s: float
    pressure: Cubic
    ttc: Cubic
    impulse_nms: float  # J = 4 G int P dt required by the impulse condition (N m s)
    tyre_saturated: bool  # the planned force per wheel reached the tyre's peak
    pressure_clamped: bool  # the profile leaves [0, max_pressure]: impulse not met exactly
    drive_torque_nm: float  # T_s at t0, held in the impulse condition
    #: what is commanded: ``pressure`` itself, or (jerk budget, filtered path) the cubic to
    #: the same end value stretched until its peak rate is the budget (its first T is used)
    shaped: Cubic

    def __init__(
        self,
        t0_s: float,
        pressure: Cubic,
        ttc: Cubic,
        impulse_nms: float,
        tyre_saturated: bool,
        pressure_clamped: bool,
        drive_torque_nm: float,
        shaped: Cubic,
    ) -> None:
        object.__setattr__(self, "t0_s", t0_s)
        object.__setattr__(self, "pressure", pressure)
        object.__setattr__(self, "ttc", ttc)
        object.__setattr__(self, "impulse_nms", impulse_nms)
        object.__setattr__(self, "tyre_saturated", tyre_saturated)
        object.__setattr__(self, "pressure_clamped", pressure_clamped)
        object.__setattr__(self, "drive_torque_nm", drive_torque_nm)
        object.__setattr__(self, "shaped", shaped)


@dataclass(frozen=True, slots=True, init=False)
class WheelEnd:
    """Wheel angular speeds (rad/s) the plan gives at one instant, per axle."""

    front_radps: float
    rear_radps: float
    saturated: bool

    def __init__(self, front_radps: float, rear_radps: float, saturated: bool) -> None:
        object.__setattr__(self, "front_radps", front_radps)
        object.__setattr__(self, "rear_radps", rear_radps)
        object.__setattr__(self, "saturated", saturated)


def clamp_ttc_slope(ttc_now_s: float, slope: float, params: ControllerParams) -> float:
    """Clamp the finite-difference TTC slope to ``[-TTC0 / T, +TTC0 / T]``.

    The lower bound keeps the Hermite TTC profile positive on the window (the profile is
    then ``>= TTC0 (1 - u)^2 (1 + u) + TTC_brake (3 u^2 - 2 u^3) > 0``), so that the gap ODE
    never divides by zero; the symmetric upper bound limits the overshoot a noisy positive
    slope would ask for (at ``+TTC0 / T`` the profile peaks about 13 % above the straight
    line). A non-finite slope takes the bound of its sign.
    """
    t = params.algorithm.recovery_time_s
    hi = ttc_now_s / t
    lo = -hi
    if not math.isfinite(slope):
        return lo if slope < 0.0 else hi
    return lo if slope < lo else (hi if slope > hi else slope)


def wheel_speeds_at(
    params: ControllerParams,
    ego_speed_mps: float,
    ego_accel_mps2: float,
    total_force_n: float,
    road_grade_pct: float,
) -> WheelEnd:
    """Eq. 6 with slip from the tyre curve: each wheel carries a quarter of the force.

    Loads with longitudinal transfer at the planned acceleration, half an axle per wheel.
    """
    front_n, rear_n = axle_loads_n(ego_accel_mps2, params.vehicle, road_grade_pct)
    braking_per_wheel_n = -0.25 * total_force_n
    slip_f, sat_f = slip_for_braking_force(braking_per_wheel_n, 0.5 * front_n, params.tyre)
    slip_r, sat_r = slip_for_braking_force(braking_per_wheel_n, 0.5 * rear_n, params.tyre)
    v = ego_speed_mps if ego_speed_mps > 0.0 else 0.0
    r = params.vehicle.rolling_radius_m
    return WheelEnd(v * (1.0 - slip_f) / r, v * (1.0 - slip_r) / r, sat_f or sat_r)


def _quadrature_weights(steps: int, h: float) -> list[float]:
    """Composite Simpson weights on ``steps + 1`` points (trapezoid on a last odd step)."""
    w = [0.0] * (steps + 1)
    even = steps - (steps % 2)
    for i in range(0, even, 2):
        w[i] += h / 3.0
        w[i + 1] += 4.0 * h / 3.0
        w[i + 2] += h / 3.0
    if steps % 2:
        w[steps - 1] += 0.5 * h
        w[steps] += 0.5 * h
    return w


def required_impulse_nms(
    params: ControllerParams,
    ego: EgoPlan,
    drive_torque_nm: float,
    road_grade_pct: float,
) -> tuple[float, bool]:
    """``J = 4 G int P dt`` (N m s) from the planned ego motion, and the tyre-saturation flag.

    ``int m a_E dt`` is taken exactly as ``m (v_E(T) - v_E(0))``; drag and rolling
    resistance are integrated with Simpson's rule on the ODE grid. The drive torque at the
    wheels is held at its value at t0 over the plan.
    """
    veh = params.vehicle
    m = veh.mass_kg
    r = veh.rolling_radius_m
    steps = len(ego.tau_s) - 1
    duration_s = ego.tau_s[-1]
    h = duration_s / steps
    weights = _quadrature_weights(steps, h)
    # drag_force_n and rolling_resistance_force_n inlined (same formulas) for speed; the
    # tests check them against the physics functions.
    drag_k = 0.5 * veh.frontal_area_m2 * veh.air_density_kgpm3 * veh.drag_coefficient
    weight_cos_n = m * veh.gravity_mps2 * math.cos(grade_angle_rad(road_grade_pct))
    fr0 = veh.rolling_resistance_coeff
    fr1 = veh.rolling_resistance_speed_coeff_spm
    int_v2 = 0.0
    int_roll = 0.0
    for w, v in zip(weights, ego.ego_speed_mps, strict=True):
        if v > 0.0:
            int_v2 += w * v * v
            int_roll += w * (fr0 + fr1 * v)
    int_drag = drag_k * int_v2
    int_roll *= weight_cos_n
    grade_force_n = m * veh.gravity_mps2 * math.sin(grade_angle_rad(road_grade_pct))
    v0, v1 = ego.ego_speed_mps[0], ego.ego_speed_mps[-1]
    int_force = m * (v1 - v0) + int_drag + grade_force_n * duration_s
    a0, a1 = ego.ego_accel_mps2[0], ego.ego_accel_mps2[-1]
    f0 = m * a0 + drag_force_n(max(v0, 0.0), veh) + grade_force_n
    f1 = m * a1 + drag_force_n(max(v1, 0.0), veh) + grade_force_n
    start = wheel_speeds_at(params, v0, a0, f0, road_grade_pct)
    end = wheel_speeds_at(params, v1, a1, f1, road_grade_pct)
    inertia_term = (
        2.0
        * veh.wheel_inertia_kgm2
        * ((start.front_radps - end.front_radps) + (start.rear_radps - end.rear_radps))
    )
    torque_term = drive_torque_nm * duration_s - r * int_roll - r * int_force
    return inertia_term + torque_term, start.saturated or end.saturated


def plan_recovery(
    params: ControllerParams,
    t0_s: float,
    ttc_now_s: float,
    ttc_slope: float,
    gap_m: float,
    rel_speed_mps: float,
    ego_speed_mps: float,
    lead: LeadExtrapolation,
    drive_torque_nm: float,
    road_grade_pct: float,
    start_pressure_mpa: float,
    start_rate_mpaps: float = 0.0,
    max_rate_mpaps: float = 0.0,
) -> RecoveryPlan:
    """The whole recovery plan at ``t0_s`` (one replan tick)."""
    alg = params.algorithm
    t = alg.recovery_time_s
    slope = clamp_ttc_slope(ttc_now_s, ttc_slope, params)
    ttc = ttc_profile(ttc_now_s, slope, alg.ttc_brake_s, t)
    lead_speed = ego_speed_mps + rel_speed_mps
    ego = plan_ego(ttc, gap_m, rel_speed_mps, lead_speed, lead, alg.ego_solver_steps)
    impulse, saturated = required_impulse_nms(params, ego, drive_torque_nm, road_grade_pct)
    integral_mpas = impulse / params.vehicle.brake_torque_nm_per_mpa
    p_max = alg.max_pressure_mpa
    if alg.pressure_profile == "step":
        level = integral_mpas / t
        pressure = shaped = Cubic(level, 0.0, 0.0, 0.0, t)
        clamped = not 0.0 <= level <= p_max
    else:
        p0 = min(max(start_pressure_mpa, 0.0), p_max)
        pressure = shaped = pressure_profile(p0, integral_mpas, t, start_rate_mpaps)
        clamped = not _cubic_within(pressure, 0.0, p_max)
        # The budget shapes braking build-up only: a plan that lowers the pressure (after
        # FULL, or once the TTC* recovers) keeps the paper's cubic, as a release does.
        end = min(max(pressure.value(t), 0.0), p_max)
        bound = max(max_rate_mpaps, abs(start_rate_mpaps))
        if max_rate_mpaps > 0.0 and end > p0 and peak_slope(pressure) > bound:
            # From rest the stretched cubic starts at half the budget's rate (issue 26,
            # docs/algorithm.md 10.6): at zero it would spend its first half with a jerk
            # below half the budget while the pressure the plan needs waits. A plan that
            # continues braking keeps its start rate (rate-continuous).
            r_s = start_rate_mpaps
            if p0 == 0.0 and r_s == 0.0:
                r_s = BUDGET_START_RATE_RATIO * max_rate_mpaps
            shaped = budgeted_profile(p0, r_s, end, t, max_rate_mpaps)
    return RecoveryPlan(t0_s, pressure, ttc, impulse, saturated, clamped, drive_torque_nm, shaped)


def _cubic_within(c: Cubic, lo: float, hi: float) -> bool:
    """Whether a zero-end-slope cubic stays in [lo, hi]: its extremes are at the ends or, with
    a start slope (``c1 != 0``), at the one interior root of ``P'``."""
    # c1 = 0: P' = 2 c2 tau + 3 c3 tau^2 vanishes only at tau = 0 and tau = T (c3 = -2 c2 / (3 T)).
    t = c.duration_s
    values = [c.c0, c.value(t)]
    if c.c1 != 0.0:
        values.append(c.value(_first_root(3.0 * c.c3, 2.0 * c.c2, c.c1, 1e-12 * t, t)))
    return lo <= min(values) and max(values) <= hi


def _first_root(a: float, b: float, c: float, lo: float, hi: float) -> float:
    """The smallest root of ``a x^2 + b x + c`` in ``[lo, hi]`` (``hi`` if none)."""
    roots: list[float] = []
    if abs(a) < 1e-12 * (abs(b) + abs(c) + 1e-300):
        if b != 0.0:
            roots.append(-c / b)
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            q = math.sqrt(disc)
            roots.extend(((-b - q) / (2.0 * a), (-b + q) / (2.0 * a)))
    inside = [x for x in roots if lo <= x <= hi]
    return min(inside) if inside else hi


def command_mpa(
    profile: Cubic,
    tau_s: float,
    time_constant_s: float,
    max_pressure_mpa: float,
    step: bool,
    offset_mpa: float = 0.0,
    offset_rate_mpaps: float = 0.0,
) -> tuple[float, float]:
    """(desired actual pressure, command) at ``tau_s``, both clamped to [0, max].

    Cubic: ``P_cmd = P + tau_h dP/dt`` (first-order lag inversion). A desired pressure that
    is clamped commands the clamp value itself. Step: the command is the desired value.
    ``offset_mpa`` (rate ``offset_rate_mpaps``) is added to the profile's value before the
    clamps (the drive-torque feed-forward of the filtered path, ``docs/algorithm.md`` 10.4).
    """
    p = profile.value(tau_s) + offset_mpa
    dp = profile.slope(tau_s) + offset_rate_mpaps
    if p <= 0.0:
        return 0.0, 0.0
    if p >= max_pressure_mpa:
        return max_pressure_mpa, max_pressure_mpa
    if step:
        return p, p
    cmd = p + time_constant_s * dp
    if cmd < 0.0:
        cmd = 0.0
    elif cmd > max_pressure_mpa:
        cmd = max_pressure_mpa
    return p, cmd
