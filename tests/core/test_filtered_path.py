"""The controller with the lead-state estimator in the loop (issue 15), open loop.

- A declared-exact radar bypasses the estimator: the outputs are bit for bit those of
  ``mode = "off"`` (the paper's path), so clean-input behaviour is unchanged.
- On the filtered path a recovery plan continues the desired pressure and its rate: no step
  of the command at any plan boundary, also when a plan starts in the middle of a release.
- The partial-braking jerk budget holds the ego's jerk (the drive-torque feed-forward is
  checked in closed loop, tests/closed_loop/test_noise_comfort.py, where the driver lifts off).
- The core stays pure and never raises with the filter on (hypothesis).
"""

from __future__ import annotations

import math
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from aebd.core import ControllerParams, Inputs, initial_state, step
from aebd.core.params import LeadEstimatorParams
from aebd.icd import AebMode
from tests.core import openloop
from tests.core.machine_helpers import PARAMS as SEED  # the seed's activation
from tests.core.openloop import KMH, LeadPhase

PARTIAL = (
    LeadPhase(1.0, 2.55, 90.0 * KMH, ramp_s=0.255),
    LeadPhase(5.5, 2.25, 80.0 * KMH, ramp_s=0.225),
)


def _params(**est: object) -> ControllerParams:
    return replace(SEED, estimator=LeadEstimatorParams(**est))  # type: ignore[arg-type]


def test_exact_radar_bypasses_the_estimator_bit_for_bit() -> None:
    auto = openloop.run(_params(), 110 * KMH, 50.0, PARTIAL, 10.0)
    off = openloop.run(_params(mode="off"), 110 * KMH, 50.0, PARTIAL, 10.0)
    assert not _params().estimator.active and _params(mode="off").estimator.active is False
    assert auto.outputs == off.outputs
    # ... and the filter, forced on the same exact inputs, is a different path (can fail)
    on = openloop.run(_params(mode="filter"), 110 * KMH, 50.0, PARTIAL, 10.0)
    assert on.outputs != off.outputs


def test_any_declared_noise_latency_or_missing_accel_turns_the_filter_on() -> None:
    assert _params(gap_std_m=0.05).estimator.active
    assert _params(rel_speed_std_mps=0.05).estimator.active
    assert _params(rel_accel_std_mps2=0.1).estimator.active
    assert _params(latency_s=0.02).estimator.active
    assert _params(accel_reported=False).estimator.active
    assert not _params(mode="off", gap_std_m=0.05).estimator.active


def test_filtered_plans_continue_the_command_no_step_at_plan_boundaries() -> None:
    params = _params(mode="filter")
    tr = openloop.run(params, 110 * KMH, 50.0, PARTIAL, 10.0)
    cmds = [o.pressure_req_mpa if o.brake_req_active else 0.0 for o in tr.outputs]
    modes = [o.mode for o in tr.outputs]
    starts = _plan_starts(modes)
    assert len(starts) >= 3  # several plans
    for k in starts:
        # The boundary continues the last cycles' change: the command departs from its
        # linear extrapolation by a curvature term only (P'' changes between plans), far
        # below a step of tau_h P' (0.06 s x 1 MPa/s = 0.06 MPa), whatever the previous plan
        # or ramp was doing.
        for j in (k, k + 1):
            assert abs(cmds[j] - (2.0 * cmds[j - 1] - cmds[j - 2])) <= 2e-3, (
                j,
                cmds[j - 2 : j + 1],
            )


def _peak_jerk(params: ControllerParams) -> float:
    tr = openloop.run(params, 110 * KMH, 50.0, PARTIAL, 10.0)
    a = tr.ego_accel_mps2
    assert all(o.mode != AebMode.FULL for o in tr.outputs)
    return max(abs(a[k] - a[k - 1]) / 0.002 for k in range(1, len(a)))


def test_the_jerk_budget_holds_the_egos_jerk_in_partial_braking() -> None:
    """Open loop (the plant is 4 G P / (m r) behind the hydraulic lag): with the budget the
    ego's jerk stays within it (the plan's pressure rate is j m r / (4 G)); without it the
    paper's cubic on the second lead braking asks for more (can fail)."""
    budget = LeadEstimatorParams().partial_max_jerk_mps3
    with_budget = _peak_jerk(_params(mode="filter"))
    lower = _peak_jerk(_params(mode="filter", partial_max_jerk_mps3=1.5))
    without = _peak_jerk(_params(mode="filter", partial_max_jerk_mps3=0.0))
    assert with_budget <= budget * 1.01, with_budget
    assert lower <= 1.5 * 1.01, lower
    assert without > 1.5 * budget, without


def _plan_starts(modes: list[AebMode]) -> list[int]:
    """Cycles where a plan starts: entering RECOVERY, then every 250 cycles (0.5 s) in it."""
    out: list[int] = []
    run_start = -1
    for k in range(1, len(modes)):
        if modes[k] == AebMode.RECOVERY:
            if modes[k - 1] != AebMode.RECOVERY:
                run_start = k
            if (k - run_start) % 250 == 0:
                out.append(k)
    return out


def test_the_command_rate_is_bounded_under_noise() -> None:
    """White radar noise (0.05 m, 0.05 m/s, 0.1 m/s^2) on the partial scenario: the command
    never changes faster than the clean cubic's steepest part, within 30 %."""
    import random

    rnd = random.Random(3)
    noisy = _params(gap_std_m=0.05, rel_speed_std_mps=0.05, rel_accel_std_mps2=0.1)

    def rates(params: ControllerParams, sigma: float) -> float:
        prev = [0.0]
        worst = [0.0]

        def on_tick(k: int, out: object) -> None:
            del k
            p = out.pressure_req_mpa if out.brake_req_active else 0.0  # type: ignore[attr-defined]
            worst[0] = max(worst[0], abs(p - prev[0]) / 0.002)
            prev[0] = p

        orig = openloop._quantized

        def noise(i: Inputs) -> Inputs:
            return replace(
                i,
                gap_m=max(i.gap_m + rnd.gauss(0.0, 0.05 * sigma), 0.0),
                rel_speed_mps=i.rel_speed_mps + rnd.gauss(0.0, 0.05 * sigma),
                rel_accel_mps2=i.rel_accel_mps2 + rnd.gauss(0.0, 0.1 * sigma),
            )

        openloop._quantized = noise  # type: ignore[assignment]
        try:
            openloop.run(params, 110 * KMH, 50.0, PARTIAL, 10.0, on_tick, quantize=sigma > 0)
        finally:
            openloop._quantized = orig  # type: ignore[assignment]
        return worst[0]

    clean = rates(_params(mode="filter"), 0.0)
    filtered = rates(noisy, 1.0)
    assert filtered <= 1.3 * clean, (filtered, clean)


@settings(max_examples=60, deadline=None)
@given(
    gap=st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf])),
    rel_v=st.one_of(st.floats(-100, 100), st.just(math.nan)),
    rel_a=st.one_of(st.floats(-50, 50), st.just(math.nan)),
    t_sample=st.one_of(st.floats(-1.0, 2.0), st.sampled_from([math.nan, -math.inf])),
    ego_v=st.floats(-1.0, 60.0),
    latency=st.sampled_from([0.0, 0.02, 0.05]),
)
def test_filtered_step_never_raises(
    gap: float, rel_v: float, rel_a: float, t_sample: float, ego_v: float, latency: float
) -> None:
    params = _params(mode="filter", latency_s=latency, gap_std_m=0.1)
    state = initial_state(params)
    for k in range(4):
        now = 0.002 * k
        early = k < 2
        inputs = Inputs(
            True,
            30.0 if early else gap,
            -3.0 if early else rel_v,
            rel_a,
            now if early else t_sample,
            ego_v,
            -1.0,
            0.0,
            0.0,
            (max(ego_v, 0.0) / 0.353,) * 4,
            0.0,
            0.0,
            False,
            True,
        )
        state, out = step(params, state, inputs, now)
        assert not out.reason.startswith("fault:internal"), out.reason
        assert math.isfinite(out.pressure_req_mpa)
