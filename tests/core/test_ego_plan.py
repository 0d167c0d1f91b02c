"""The ego plan: Eq. 2 substituted back, RK4 against scipy RK45, lead extrapolation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from aebd.core import ControllerParams, ttc_star
from aebd.core.ego_plan import gap_accel_mps2, plan_ego
from aebd.core.lead import (
    EMPTY_HISTORY,
    LeadExtrapolation,
    add_sample,
    braking_ramp_drop_mps2,
    fit_lead,
)
from aebd.core.profiles import Cubic, ttc_profile
from aebd.core.recovery import clamp_ttc_slope

T = 0.5
NO_LEAD_ACCEL = LeadExtrapolation(-2.0, 0.0, 0.0, -12.0, 5.0)

CASES = [
    # (gap, rel_speed, rel_accel, ttc slope) - TTC*(t0) follows from the first three.
    (30.0, -8.0, -1.0, -1.0),
    (50.0, -5.0, -2.55, -2.0),
    (20.0, -2.0, -6.0, -8.0),
    (12.0, -4.0, 0.0, 0.5),
    (40.0, 2.0, -4.0, -1.0),
]


def _profile(gap: float, v: float, a: float, slope: float) -> Cubic:
    y0 = ttc_star(gap, v, a)
    return ttc_profile(y0, clamp_ttc_slope(y0, slope, ControllerParams()), 5.0, T)


@pytest.mark.parametrize(("gap", "v", "a", "slope"), CASES)
def test_planned_motion_reproduces_ttc_profile(
    gap: float, v: float, a: float, slope: float
) -> None:
    ttc = _profile(gap, v, a, slope)
    plan = plan_ego(ttc, gap, v, 25.0, NO_LEAD_ACCEL, 50)
    # The ODE's initial acceleration equals the measured one (TTC*(t0) is a root).
    assert plan.rel_accel_mps2[0] == pytest.approx(a, abs=1e-9)
    for tau, s, sd, sdd in zip(
        plan.tau_s, plan.gap_m, plan.rel_speed_mps, plan.rel_accel_mps2, strict=True
    ):
        assert ttc_star(s, sd, sdd) == pytest.approx(ttc.value(tau), rel=1e-9)


@pytest.mark.parametrize(("gap", "v", "a", "slope"), CASES)
def test_rk4_matches_rk45(gap: float, v: float, a: float, slope: float) -> None:
    ttc = _profile(gap, v, a, slope)
    steps = ControllerParams().algorithm.ego_solver_steps  # the loop's own grid
    plan = plan_ego(ttc, gap, v, 25.0, NO_LEAD_ACCEL, steps)

    def rhs(t: float, y: np.ndarray) -> list[float]:
        return [y[1], gap_accel_mps2(y[0], y[1], ttc.value(t))]

    ref = solve_ivp(
        rhs, (0.0, T), [gap, v], method="RK45", rtol=1e-10, atol=1e-12, t_eval=list(plan.tau_s)
    )
    assert ref.success
    for i, s in enumerate(plan.gap_m):
        assert s == pytest.approx(ref.y[0][i], rel=1e-6)
        assert plan.rel_speed_mps[i] == pytest.approx(ref.y[1][i], rel=1e-6, abs=1e-6)


def test_rk4_coarse_grid_would_fail_a_tight_tolerance() -> None:
    """Four steps on a stiff-ish profile are measurably off: the comparison above can fail."""
    gap, v, a, slope = CASES[2]
    ttc = _profile(gap, v, a, slope)
    fine = plan_ego(ttc, gap, v, 25.0, NO_LEAD_ACCEL, 400)
    coarse = plan_ego(ttc, gap, v, 25.0, NO_LEAD_ACCEL, 4)
    assert abs(coarse.gap_m[-1] - fine.gap_m[-1]) / fine.gap_m[-1] > 1e-6


@settings(max_examples=200)
@given(
    y0=st.floats(min_value=0.5, max_value=5.0),
    slope=st.floats(min_value=-1e6, max_value=1e6),
)
def test_slope_clamp_keeps_the_profile_positive(y0: float, slope: float) -> None:
    params = ControllerParams()
    m = clamp_ttc_slope(y0, slope, params)
    target = params.algorithm.ttc_brake_s
    c = ttc_profile(y0, m, target, T)
    values = [c.value(T * k / 200) for k in range(201)]
    assert min(values) > 0.0
    assert max(values) <= 1.15 * max(y0, target)


def test_ego_motion_from_lead_and_gap() -> None:
    lead = LeadExtrapolation(-3.0, 0.0, 0.0, -12.0, 5.0)
    ttc = _profile(30.0, -8.0, -1.0, -1.0)
    plan = plan_ego(ttc, 30.0, -8.0, 22.0, lead, 50)
    for i in range(len(plan.tau_s)):
        expected_v = plan.lead_speed_mps[i] - plan.rel_speed_mps[i]
        assert plan.ego_speed_mps[i] == pytest.approx(expected_v)
        assert plan.ego_accel_mps2[i] == pytest.approx(
            plan.lead_accel_mps2[i] - plan.rel_accel_mps2[i]
        )
        assert plan.lead_speed_mps[i] == pytest.approx(22.0 - 3.0 * plan.tau_s[i], rel=1e-12)


def test_lead_speed_stops_at_zero() -> None:
    lead = LeadExtrapolation(-10.0, 0.0, 0.0, -12.0, 5.0)
    ttc = _profile(30.0, -2.0, -9.0, -1.0)
    plan = plan_ego(ttc, 30.0, -2.0, 2.0, lead, 50)
    assert min(plan.lead_speed_mps) == 0.0
    stopped = [i for i, v in enumerate(plan.lead_speed_mps) if v == 0.0]
    assert all(plan.lead_accel_mps2[i] == 0.0 for i in stopped)


# --- lead extrapolation ------------------------------------------------------------------


def _history(times: list[float], accels: list[float], window: float = 0.2):  # type: ignore[no-untyped-def]
    h = EMPTY_HISTORY
    for t, a in zip(times, accels, strict=True):
        h = add_sample(h, t, a, window)
    return h


def test_fit_recovers_a_quadratic_exactly() -> None:
    times = [0.002 * k for k in range(100)]
    t0 = times[-1]
    accels = [-1.0 - 3.0 * (t - t0) - 20.0 * (t - t0) ** 2 for t in times]
    fit = fit_lead(_history(times, accels), t0, -12.0, 5.0, 0.0)
    assert (fit.b0, fit.b1, fit.b2) == pytest.approx((-1.0, -3.0, -20.0), rel=1e-6, abs=1e-8)
    # Inside the observed range [-1.19, -0.8875] the second-order shape is kept ...
    assert fit.accel_mps2(0.03) == pytest.approx(-1.0 - 0.09 - 0.018)
    # ... beyond it the prediction is bounded by the observations.
    assert fit.accel_mps2(0.5) == pytest.approx(min(accels))


def test_fit_of_a_ramp_in_progress_holds_its_current_level() -> None:
    """A lead whose deceleration builds up at 10 m/s^3 is not predicted to keep building."""
    times = [0.002 * k for k in range(100)]
    accels = [-10.0 * t for t in times]  # -1.98 m/s^2 at the last sample
    fit = fit_lead(_history(times, accels), times[-1], -12.0, 5.0, 0.0)
    assert fit.accel_mps2(0.0) == pytest.approx(accels[-1], abs=1e-9)
    assert fit.accel_mps2(0.5) == pytest.approx(accels[-1], abs=1e-9)
    literal = fit_lead(_history(times, accels), times[-1], -12.0, 5.0, 0.0, bounded=False)
    assert literal.accel_mps2(0.5) == pytest.approx(-6.98, abs=1e-6)  # the paper's literal


def test_a_braking_ramp_in_progress_goes_on_for_as_long_again() -> None:
    """``braking_ramp``: a build-up seen for 40 ms (0 to -1.6 m/s^2 at 40 m/s^3, the
    paper_full lead's onset) is predicted to reach -3.2 m/s^2 and hold there; a steady lead
    and a lead releasing its brake are predicted as without it."""
    times = [0.002 * k for k in range(101)]
    onset = [0.0 if t <= 0.16 else -40.0 * (t - 0.16) for t in times]
    assert braking_ramp_drop_mps2(tuple(onset)) == pytest.approx(1.6)
    ramp = fit_lead(_history(times, onset), times[-1], -12.0, 5.0, 0.0, braking_ramp=True)
    held = fit_lead(_history(times, onset), times[-1], -12.0, 5.0, 0.0)
    assert ramp.accel_mps2(0.0) == pytest.approx(-1.6, abs=1e-9)
    assert ramp.accel_mps2(0.5) == pytest.approx(-3.2, abs=1e-9)
    assert held.accel_mps2(0.5) == pytest.approx(-1.6, abs=1e-9)
    steady = [-2.0] * len(times)
    assert braking_ramp_drop_mps2(tuple(steady)) == 0.0
    releasing = [-2.0 + 5.0 * t for t in times]
    assert braking_ramp_drop_mps2(tuple(releasing)) == 0.0
    for accels in (steady, releasing):
        a = fit_lead(_history(times, accels), times[-1], -12.0, 5.0, 0.0, braking_ramp=True)
        b = fit_lead(_history(times, accels), times[-1], -12.0, 5.0, 0.0)
        assert a == b


def test_fit_lower_orders_with_few_samples() -> None:
    one = fit_lead(_history([1.0], [-2.0]), 1.0, -12.0, 5.0, 9.0)
    assert (one.b0, one.b1, one.b2) == (-2.0, 0.0, 0.0)
    two = fit_lead(_history([1.0, 1.1], [-2.0, -3.0]), 1.1, -12.0, 5.0, 9.0)
    assert (two.b0, two.b1, two.b2) == pytest.approx((-3.0, -10.0, 0.0))
    none = fit_lead(EMPTY_HISTORY, 1.0, -12.0, 5.0, -4.5)
    assert none.accel_mps2(0.3) == -4.5


def test_fit_is_clamped() -> None:
    fit = LeadExtrapolation(-1.0, -100.0, 0.0, -12.0, 5.0)
    assert fit.accel_mps2(0.5) == -12.0
    fit = LeadExtrapolation(1.0, 100.0, 0.0, -12.0, 5.0)
    assert fit.accel_mps2(0.5) == 5.0


def test_history_window_and_new_samples_only() -> None:
    h = _history([0.002 * k for k in range(500)], [0.0] * 500, window=0.2)
    assert h.times_s[-1] - h.times_s[0] <= 0.2 + 1e-9
    assert len(h.times_s) == 101
    same = add_sample(h, h.times_s[-1], 5.0, 0.2)
    assert same is h  # the same radar sample seen on a later cycle is not added again
    slow = _history([0.05 * k for k in range(20)], [float(k) for k in range(20)], window=0.2)
    assert len(slow.times_s) == 5  # 20 Hz radar: 0.2 s holds five samples
    assert math.isclose(slow.accels_mps2[-1], 19.0)


def test_stopped_lead_can_start_again() -> None:
    lead = LeadExtrapolation(1.5, 0.0, 0.0, -12.0, 5.0)
    ttc = _profile(10.0, -3.0, -1.0, -1.0)
    plan = plan_ego(ttc, 10.0, -3.0, 0.0, lead, 50)
    assert plan.lead_speed_mps[0] == 0.0
    assert plan.lead_speed_mps[-1] == pytest.approx(1.5 * 0.5, rel=1e-12)


@pytest.mark.parametrize("onset_k", [60, 90, 97])
def test_fit_is_anchored_at_the_newest_sample(onset_k: int) -> None:
    """At a braking onset the plan starts from the measured lead acceleration.

    An unanchored least-squares quadratic through a window that is mostly zeros and ends in a
    ramp does not pass through the newest sample; the plan would then start from an ego
    acceleration (a_L(0) - s''(0)) other than the measured one.
    """
    times = [0.002 * k for k in range(100)]
    accels = [0.0 if k < onset_k else -40.0 * 0.002 * (k - onset_k) for k in range(100)]
    fit = fit_lead(_history(times, accels), times[-1], -12.0, 5.0, 0.0)
    assert fit.accel_mps2(0.0) == pytest.approx(accels[-1], abs=1e-9)
    # Between radar samples (t0 after the newest sample) the anchor still holds at t_n.
    later = fit_lead(_history(times, accels), times[-1] + 0.001, -12.0, 5.0, 0.0)
    assert later.accel_mps2(-0.001) == pytest.approx(accels[-1], abs=1e-9)


def test_unreachable_ttc_profile_plans_no_collision_instead_of_the_larger_root() -> None:
    """Closing at 6 m/s on 12 m, TTC* can be at most 2 s / |v| = 4 s: a profile to 5 s is
    unreachable. The plain ODE would follow the larger root (TTC(t) = 5 s while the real TTC*
    falls); the guarded plan asks for the no-collision relative deceleration instead."""
    gap, rel_v, rel_a = 12.0, -6.0, 1.44
    ttc0 = ttc_star(gap, rel_v, rel_a)
    profile = ttc_profile(ttc0, 0.0, 5.0, T)
    plan = plan_ego(profile, gap, rel_v, 16.67, NO_LEAD_ACCEL, 200)
    rows = zip(plan.tau_s, plan.gap_m, plan.rel_speed_mps, plan.rel_accel_mps2, strict=True)
    guarded = 0
    for tau, s, v, a in rows:
        assert s > 0.0
        if v < 0.0 and profile.value(tau) * -v > 2.0 * s:
            guarded += 1
            assert a >= v * v / (2.0 * s)  # at or beyond the no-collision boundary
    assert guarded > 0
    end = len(plan.gap_m) - 1
    assert ttc_star(plan.gap_m[end], plan.rel_speed_mps[end], plan.rel_accel_mps2[end]) == math.inf
    # The unguarded ODE on the same profile: TTC(t) is then the larger root, TTC* stays finite.
    s_, v_ = gap, rel_v
    h = T / 2000
    for k in range(2000):
        y = profile.value(k * h)
        v_ += h * (-2.0 * (v_ * y + s_) / (y * y))
        s_ += h * v_
    a_end = -2.0 * (v_ * 5.0 + s_) / 25.0
    assert ttc_star(s_, v_, a_end) < 5.0 - 0.5
