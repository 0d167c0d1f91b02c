"""The recovery pressure (Eq. 3-11): impulse condition, the sign of Eq. 11, step baseline."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from aebd.core import AlgorithmParams, ControllerParams, ttc_star
from aebd.core.ego_plan import EgoPlan, plan_ego
from aebd.core.lead import LeadExtrapolation
from aebd.core.profiles import ttc_profile
from aebd.core.recovery import (
    clamp_ttc_slope,
    plan_recovery,
    required_impulse_nms,
    wheel_speeds_at,
)
from aebd.physics import drag_force_n, rolling_resistance_force_n
from aebd.physics.loads import grade_angle_rad

PARAMS = ControllerParams()
LEAD = LeadExtrapolation(-3.0, 0.0, 0.0, -12.0, 5.0)
GAP, REL_V, EGO_V = 30.0, -6.0, 30.0
REL_A = -3.0 + 0.5  # lead -3, ego -0.5


def _ego(params: ControllerParams = PARAMS) -> EgoPlan:
    y0 = ttc_star(GAP, REL_V, REL_A)
    ttc = ttc_profile(y0, clamp_ttc_slope(y0, -1.5, params), 5.0, 0.5)
    return plan_ego(ttc, GAP, REL_V, EGO_V + REL_V, LEAD, params.algorithm.ego_solver_steps)


def _trapezoid(xs: tuple[float, ...], ys: list[float]) -> float:
    return sum(0.5 * (xs[i + 1] - xs[i]) * (ys[i] + ys[i + 1]) for i in range(len(xs) - 1))


def _total_force(params: ControllerParams, v: float, a: float, grade: float) -> float:
    veh = params.vehicle
    theta = grade_angle_rad(grade)
    return veh.mass_kg * a + drag_force_n(v, veh) + veh.mass_kg * veh.gravity_mps2 * math.sin(theta)


def _wheel_momentum(params: ControllerParams, ego: EgoPlan, i: int, grade: float) -> float:
    """Sum over the four wheels of I omega at grid point i, from the planned slip (Eq. 6)."""
    v, a = ego.ego_speed_mps[i], ego.ego_accel_mps2[i]
    w = wheel_speeds_at(params, v, a, _total_force(params, v, a, grade), grade)
    return 2.0 * params.vehicle.wheel_inertia_kgm2 * (w.front_radps + w.rear_radps)


@pytest.mark.parametrize(("drive_nm", "grade"), [(0.0, 0.0), (300.0, 4.0), (-150.0, -6.0)])
def test_consistent_sign_reproduces_the_planned_wheel_speed(drive_nm: float, grade: float) -> None:
    """Integrate Eq. 7-8 forward with the planned pressure: the wheels end where planned.

    With the paper's literal Eq. 11 (I (omega_end - omega_start)) the same integration ends
    with the wheels *faster* than at the start while the car decelerates: wrong.
    """
    params = PARAMS
    veh = params.vehicle
    ego = _ego(params)
    impulse, saturated = required_impulse_nms(params, ego, drive_nm, grade)
    assert not saturated
    l_start = _wheel_momentum(params, ego, 0, grade)
    l_end = _wheel_momentum(params, ego, len(ego.tau_s) - 1, grade)
    assert l_end < l_start  # the wheels decelerate with the car
    inertia_term = l_start - l_end
    # Independent quadrature (trapezoid) of the road and rolling-resistance torques.
    r = veh.rolling_radius_m
    road_and_rr = [
        r * _total_force(params, v, a, grade) + r * rolling_resistance_force_n(v, veh, grade)
        for v, a in zip(ego.ego_speed_mps, ego.ego_accel_mps2, strict=True)
    ]
    other_torques = drive_nm * ego.tau_s[-1] - _trapezoid(ego.tau_s, road_and_rr)
    for for_sign, expect_ok in ((impulse, True), (impulse - 2.0 * inertia_term, False)):
        # for_sign = 4 G int P dt of the consistent form, then of the paper's literal form.
        l_fwd_end = l_start + other_torques - for_sign
        if expect_ok:
            assert l_fwd_end == pytest.approx(l_end, abs=0.02 * inertia_term)
        else:
            assert abs(l_fwd_end - l_end) > 1.5 * inertia_term
            assert l_fwd_end > l_start


def test_plan_meets_the_impulse_condition() -> None:
    t0 = 7.0
    plan = plan_recovery(
        PARAMS, t0, ttc_star(GAP, REL_V, REL_A), -1.5, GAP, REL_V, EGO_V, LEAD, 0.0, 0.0, 0.4
    )
    g = PARAMS.vehicle.brake_gain_nm_per_mpa
    assert plan.t0_s == t0
    assert not plan.pressure_clamped
    assert plan.pressure.value(0.0) == 0.4
    assert plan.pressure.integral(0.5) * 4.0 * g == pytest.approx(plan.impulse_nms, rel=1e-12)
    # A braking plan: positive impulse, pressure rising from p0.
    assert plan.impulse_nms > 0.0
    assert plan.pressure.value(0.5) > 0.4


def test_impulse_magnitude_is_plausible() -> None:
    """J/(4 G T) ~ (m |a_mean| - drag - rolling) r / (4 G): within the inertia correction."""
    params = PARAMS
    veh = params.vehicle
    ego = _ego(params)
    impulse, _ = required_impulse_nms(params, ego, 0.0, 0.0)
    dv = ego.ego_speed_mps[-1] - ego.ego_speed_mps[0]
    mean_speed = sum(ego.ego_speed_mps) / len(ego.ego_speed_mps)
    approx = -veh.rolling_radius_m * (
        veh.mass_kg * dv
        + 0.5 * (drag_force_n(mean_speed, veh) + rolling_resistance_force_n(mean_speed, veh))
    )
    assert impulse == pytest.approx(approx, rel=0.05)


def test_step_profile_applies_the_same_impulse_as_a_constant() -> None:
    step_params = replace(PARAMS, algorithm=AlgorithmParams(pressure_profile="step"))
    args = (3.0, ttc_star(GAP, REL_V, REL_A), -1.5, GAP, REL_V, EGO_V, LEAD, 0.0, 0.0, 0.7)
    cubic = plan_recovery(PARAMS, *args)
    step = plan_recovery(step_params, *args)
    assert step.impulse_nms == pytest.approx(cubic.impulse_nms, rel=1e-12)
    assert step.pressure.value(0.0) == step.pressure.value(0.37) == step.pressure.value(0.5)
    assert step.pressure.integral(0.5) == pytest.approx(cubic.pressure.integral(0.5), rel=1e-12)


def test_no_braking_needed_clamps_to_zero_and_flags_it() -> None:
    # Closing slowly, lead accelerating: the plan needs traction, not braking.
    lead = LeadExtrapolation(1.0, 0.0, 0.0, -12.0, 5.0)
    plan = plan_recovery(PARAMS, 0.0, 4.6, 0.0, 25.0, -5.5, 30.0, lead, 0.0, 0.0, 0.0)
    assert plan.impulse_nms < 0.0
    assert plan.pressure_clamped


def test_tyre_saturation_is_flagged() -> None:
    # A very hard recovery on a slippery road asks for more than the tyres can give.
    from aebd.physics.params import TyreParams

    icy = replace(PARAMS, tyre=TyreParams(road_friction=0.1))
    lead = LeadExtrapolation(-8.0, 0.0, 0.0, -12.0, 5.0)
    plan = plan_recovery(icy, 0.0, 2.2, -1.0, 15.0, -3.0, 30.0, lead, 0.0, 0.0, 0.0)
    assert plan.tyre_saturated
    dry = plan_recovery(PARAMS, 0.0, 4.0, -0.5, 40.0, -6.0, 30.0, LEAD, 0.0, 0.0, 0.0)
    assert not dry.tyre_saturated


def test_wheel_speed_from_slip() -> None:
    w = wheel_speeds_at(PARAMS, 20.0, -3.0, -1830.0 * 3.0, 0.0)
    r = PARAMS.vehicle.rolling_radius_m
    assert 0.0 < w.front_radps < 20.0 / r
    assert 0.0 < w.rear_radps < 20.0 / r
    free = wheel_speeds_at(PARAMS, 20.0, 0.0, 0.0, 0.0)
    assert free.front_radps == pytest.approx(20.0 / r)


@pytest.mark.parametrize("grade", [0.0, 5.0, -8.0])
def test_impulse_equals_its_definition_with_the_physics_functions(grade: float) -> None:
    """The inlined drag/rolling formulas of the planner equal aebd.physics (Simpson, scipy)."""
    from scipy.integrate import simpson

    veh_params = replace(
        PARAMS,
        vehicle=replace(PARAMS.vehicle, rolling_resistance_speed_coeff_spm=0.0004),
    )
    veh = veh_params.vehicle
    ego = _ego(veh_params)
    drive = 120.0
    impulse, _ = required_impulse_nms(veh_params, ego, drive, grade)
    r = veh.rolling_radius_m
    taus = list(ego.tau_s)
    forces = [
        _total_force(veh_params, v, a, grade)
        for v, a in zip(ego.ego_speed_mps, ego.ego_accel_mps2, strict=True)
    ]
    rolls = [rolling_resistance_force_n(v, veh, grade) for v in ego.ego_speed_mps]
    inertia = _wheel_momentum(veh_params, ego, 0, grade) - _wheel_momentum(
        veh_params, ego, len(taus) - 1, grade
    )
    expected = inertia + drive * taus[-1] - r * simpson(rolls, x=taus) - r * simpson(forces, x=taus)
    assert impulse == pytest.approx(expected, rel=1e-6)
