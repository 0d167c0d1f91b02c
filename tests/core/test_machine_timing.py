"""Timers counted in ticks, FCW, full-braking hold, ramp-outs, slow radars, continuity."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import pytest

from aebd.core import AlgorithmParams, initial_state, step
from aebd.icd import AebMode, AebState
from tests.core.machine_helpers import (
    BRAKE,
    CLEAR,
    DT,
    EMERG,
    FCW_BAND,
    NO_LEAD,
    OPENING,
    PARAMS,
    Runner,
    mk,
)

S = AebState
HARD = mk(-3.0, gap=30.0, rel_a=-4.0)  # TTC* 3.2 s with the lead decelerating


def test_plan_lasts_exactly_250_ticks_then_releases() -> None:
    r = Runner()
    r.tick(BRAKE)
    first_plan = r.state.plan
    assert first_plan is not None and first_plan.t0_s == 0.0
    for k in range(1, 250):
        out = r.tick(CLEAR)
        assert out.state == S.PARTIAL_RECOVERY, k
        assert r.state.plan is first_plan
    out = r.tick(CLEAR)  # tick 250 = 0.5 s
    assert out.state == S.PARTIAL_RELEASE and out.mode == AebMode.RELEASE
    # The release lasts 2 s = 1000 ticks, then STANDBY.
    for k in range(1, 1000):
        assert r.tick(CLEAR).state == S.PARTIAL_RELEASE, k
    out = r.tick(CLEAR)
    assert out.state == S.STANDBY and out.pressure_req_mpa == 0.0 and not out.brake_req_active


def test_replan_every_250_ticks_while_ttc_stays_low() -> None:
    r = Runner()
    starts = []
    for _ in range(1000):
        r.tick(BRAKE)
        assert r.state.plan is not None
        if not starts or r.state.plan.t0_s != starts[-1]:
            starts.append(r.state.plan.t0_s)
    assert starts == pytest.approx([0.0, 0.5, 1.0, 1.5])


def test_accumulated_clock_gives_the_same_tick_count() -> None:
    """now_s accumulated by repeated addition (drifting float) still ends after 250 ticks."""
    params = PARAMS
    state = initial_state(params)
    t = 0.0
    states = []
    for k in range(251):
        inputs = replace(BRAKE if k == 0 else CLEAR, lead_sample_time_s=t)
        state, out = step(params, state, inputs, t)
        states.append(out.state)
        t += DT
    assert states[249] == S.PARTIAL_RECOVERY and states[250] == S.PARTIAL_RELEASE


def test_full_holds_until_relative_speed_positive() -> None:
    r = Runner()
    assert r.tick(EMERG).state == S.FULL
    assert r.outputs[-1].pressure_req_mpa == PARAMS.algorithm.full_brake_pressure_mpa
    # Closing slowly with a comfortable TTC*: still FULL (no release after full braking).
    for v in (-20.0, -5.0, -0.5, -0.01, 0.0):
        out = r.tick(mk(v))
        assert out.state == S.FULL and out.mode == AebMode.FULL, v
        assert out.pressure_req_mpa == PARAMS.algorithm.full_brake_pressure_mpa
    out = r.tick(mk(0.01))
    assert out.state == S.STANDBY and out.pressure_req_mpa == 0.0  # step off
    assert out.reason == "rel_speed>0"


def test_full_exit_into_recovery_continues_from_full_pressure() -> None:
    # Opening but the lead decelerates hard: TTC* in the braking band right after FULL.
    r = Runner()
    r.run(EMERG, 10)
    # 20 + 0.5 t - 0.25 t^2 = 0 -> t = 1 + sqrt(81) = 10 s > ttc_brake: STANDBY.
    out = r.tick(mk(0.5, gap=20.0, rel_a=-0.5))
    assert out.ttc_star_s == pytest.approx(10.0)
    assert out.state == S.STANDBY
    r = Runner()
    r.run(EMERG, 10)
    out = r.tick(mk(0.5, gap=10.0, rel_a=-1.5))  # 10 + 0.5 t - 0.75 t^2: t = 4.0 s
    assert out.ttc_star_s == pytest.approx(4.0)
    assert out.state == S.PARTIAL_RECOVERY
    assert r.state.plan is not None
    assert r.state.plan.pressure.value(0.0) == pytest.approx(
        PARAMS.algorithm.full_brake_pressure_mpa
    )


def test_full_ends_at_standstill_when_nothing_closes_in() -> None:
    r = Runner()
    r.tick(EMERG)
    # Both vehicles stopped 5 m apart: the relative speed is 0 and can never become > 0.
    stopped = replace(mk(0.0, gap=5.0), ego_speed_mps=0.0, wheel_speeds_radps=(0.0,) * 4)
    out = r.tick(stopped)
    assert out.state == S.STANDBY and out.reason == "standstill" and out.pressure_req_mpa == 0.0
    # Still rolling at 0.5 m/s behind a stopped lead: FULL holds.
    r = Runner()
    r.tick(EMERG)
    crawling = replace(mk(-0.5, gap=5.0), ego_speed_mps=0.5, wheel_speeds_radps=(1.4,) * 4)
    assert r.tick(crawling).state == S.FULL


def test_full_with_lead_decelerating_stays_full_when_ttc_below_emerg() -> None:
    r = Runner()
    r.tick(EMERG)
    out = r.tick(mk(0.5, gap=3.0, rel_a=-4.0))  # opening, yet contact predicted in ~1.3 s
    assert out.ttc_star_s < PARAMS.algorithm.ttc_emerg_s
    assert out.state == S.FULL


def test_fcw_raised_before_braking_and_held_500_ticks() -> None:
    r = Runner()
    out = r.tick(FCW_BAND)
    assert out.state == S.STANDBY and out.fcw
    for k in range(1, 500):
        assert r.tick(CLEAR).fcw, k  # held for fcw_min_on_s = 1 s
    assert not r.tick(CLEAR).fcw


def test_fcw_during_braking_and_not_in_fault() -> None:
    r = Runner()
    r.run(CLEAR, 3)
    assert not r.outputs[-1].fcw
    assert r.tick(BRAKE).fcw
    r.run(OPENING, 260)  # recovery plan completes, then release; TTC* infinite
    assert r.outputs[-1].state == S.PARTIAL_RELEASE
    assert r.outputs[-1].fcw  # on for at least 1 s from when it was raised (tick 3)
    r.run(OPENING, 239)
    assert r.outputs[-1].fcw  # tick 502: 0.998 s after tick 3
    r.run(OPENING, 1)
    assert not r.outputs[-1].fcw
    r2 = Runner()
    r2.tick(BRAKE)
    assert not r2.tick(mk(-11.0, flags=1)).fcw


def test_fcw_gives_warning_time_before_full_braking() -> None:
    """TTC* falling at 1 s/s (constant closing speed): FCW 4 s before FULL (6 s -> 2 s)."""
    r = Runner()
    gap, v = 70.0, -10.0
    first_fcw = first_full = None
    for k in range(3000):
        out = r.tick(mk(v, gap=gap))
        gap += v * DT
        if out.fcw and first_fcw is None:
            first_fcw = k
        if out.state == S.FULL:
            first_full = k
            break
    assert first_fcw is not None and first_full is not None
    assert (first_full - first_fcw) * DT >= 0.8


def test_no_lead_never_starts_braking() -> None:
    r = Runner()
    for _ in range(100):
        out = r.tick(mk(-30.0, gap=1.0, lead_valid=False))
        assert out.state == S.STANDBY and out.ttc_star_s == math.inf and not out.brake_req_active


def test_no_lead_lets_the_recovery_plan_finish_then_releases() -> None:
    r = Runner()
    r.tick(BRAKE)
    states = [r.tick(NO_LEAD).state for _ in range(260)]
    assert states[:249] == [S.PARTIAL_RECOVERY] * 249
    assert states[249] == S.PARTIAL_RELEASE


def _max_step(values: list[float]) -> float:
    return max(abs(b - a) for a, b in itertools.pairwise(values))


def test_pressure_is_continuous_through_recovery_replans_and_release() -> None:
    r = Runner()
    pressures = [r.tick(HARD).pressure_req_mpa for _ in range(750)]
    pressures += [r.tick(OPENING).pressure_req_mpa for _ in range(1300)]
    assert max(pressures) > 0.5  # it really braked
    # 2 ms steps of a smooth profile: no jump bigger than a few kPa, once braking runs. The
    # first command from rest is the lag compensation of a budgeted plan's start rate
    # (tau_h R / 2 = 0.06 s x 0.81 MPa/s, docs/algorithm.md 10.4) and one cycle's rise.
    assert pressures[0] == 0.0 and 0.0 < pressures[1] < 0.06
    assert _max_step(pressures[1:]) < 0.05


def test_step_profile_jumps() -> None:
    params = replace(PARAMS, algorithm=AlgorithmParams(pressure_profile="step"))
    r = Runner(params)
    pressures = [r.tick(HARD).pressure_req_mpa for _ in range(250)]
    assert pressures[0] > 0.5 and pressures[0] == pressures[100] == pressures[249]
    out = r.tick(OPENING)
    assert out.state == S.PARTIAL_RELEASE and out.pressure_req_mpa == 0.0  # steps to zero


def test_inhibit_ramps_out_smoothly_from_full() -> None:
    r = Runner()
    r.run(EMERG, 50)
    p_full = PARAMS.algorithm.full_brake_pressure_mpa
    ramp = [r.tick(mk(-30.0, switch=False)) for _ in range(1001)]
    assert all(o.state == S.INHIBITED for o in ramp)
    assert ramp[0].mode == AebMode.RELEASE and ramp[0].pressure_req_mpa == pytest.approx(p_full)
    assert _max_step([o.pressure_req_mpa for o in ramp]) < 0.05
    assert ramp[998].brake_req_active and ramp[998].pressure_req_mpa < 0.01
    assert ramp[1000].mode == AebMode.NONE and not ramp[1000].brake_req_active


def test_slow_radar_slope_uses_sample_times() -> None:
    """A 20 Hz radar: TTC* samples 50 ms apart; the plan's TTC slope is per second."""
    r = Runner()
    gap = 70.0  # TTC* 5.4 s: crosses ttc_brake after a few radar samples
    t_sample = 0.0
    for k in range(400):
        t = k * DT
        if k % 25 == 0:
            t_sample, g = t, gap
        r.tick(replace(mk(-13.0, gap=g), lead_sample_time_s=t_sample))
        gap -= 13.0 * DT
        if r.state.plan is not None:
            break
    plan = r.state.plan
    assert plan is not None
    assert plan.ttc.c1 == pytest.approx(-1.0, abs=0.05)  # TTC* = gap / 13 falls at 1 s/s


def test_lead_history_one_sample_per_radar_sample() -> None:
    r = Runner()
    for k in range(40):
        r.tick(replace(mk(-5.0), lead_sample_time_s=(k // 10) * 0.02))
    assert len(r.state.lead_history.times_s) == 4


def test_time_backwards_is_a_fault_for_one_tick() -> None:
    params = PARAMS
    state = initial_state(params)
    state, _ = step(params, state, replace(CLEAR, lead_sample_time_s=1.0), 1.0)
    state, out = step(params, state, replace(CLEAR, lead_sample_time_s=1.0), 0.5)
    assert out.state == S.FAULT and out.reason == "fault:time_backwards"
    assert state.lead_history.times_s == ()  # samples stamped on the old clock are dropped
    state, out = step(params, state, replace(CLEAR, lead_sample_time_s=0.502), 0.502)
    assert out.state == S.STANDBY


def test_eq11_extrapolation_uses_the_cycles_own_times() -> None:
    """Eq. 11-12's start values from the last two cycles: on the 2 ms grid the paper's
    ``2 P1 - P2`` bit for bit; on irregular cycles (the event-triggered loop) a pressure
    rising linearly in time is carried on exactly, whatever the steps."""
    from aebd.core.machine import _extrapolated
    from aebd.core.params import ControllerParams

    params = ControllerParams()
    st = replace(initial_state(params), last_now_s=1.002, prev_now_s=1.0)
    assert _extrapolated(params, st, 0.7, 0.6, 1.004) == (2 * 0.7 - 0.6, (0.7 - 0.6) / 0.002)
    # 3 MPa/s: 0.6 MPa at 1.0 s, 0.6021 at 1.0007 s; then 1.3 ms on
    st = replace(initial_state(params), last_now_s=1.0007, prev_now_s=1.0)
    p0, r0 = _extrapolated(params, st, 0.6021, 0.6, 1.002)
    assert r0 == pytest.approx(3.0, rel=1e-9) and p0 == pytest.approx(0.606, abs=1e-12)
    # before the second cycle: the grid form
    assert _extrapolated(params, initial_state(params), 0.2, 0.1, 0.5) == (2 * 0.2 - 0.1, 50.0)
