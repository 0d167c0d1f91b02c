"""A lead that appears while the ego's motion is changing (the estimator on, through the
core's ``step``): the ego's odometry and its accelerometer low-pass run with no lead too, so
the first estimate is compensated for the latency with the ego's known motion and the
low-pass has settled. Before, both started from the first lead cycle's raw sample: the
relative speed was off by the ego's change of speed over the latency (``a * latency_s``),
and TTC* took one raw accelerometer sample as the filtered one."""

from __future__ import annotations

import math
from dataclasses import replace

from aebd.core import ControllerParams, Inputs, initial_state, step
from aebd.core.params import LeadEstimatorParams
from aebd.core.state import ControllerState
from tests.core.machine_helpers import PARAMS as SEED  # the seed's activation

CYCLE_S = 0.002
LATENCY_S = 0.1
RADAR_PERIOD_S = 0.02
LEAD_SPEED_MPS = 10.0
T_LEAD_S = 1.0  # the lead appears


def _params(tau_s: float) -> ControllerParams:
    est = LeadEstimatorParams(
        gap_std_m=0.05,
        rel_speed_std_mps=0.05,
        accel_reported=False,
        latency_s=LATENCY_S,
        ego_accel_filter_s=tau_s,
    )
    return replace(SEED, estimator=est)


def _ego_accel(t: float) -> float:
    """The driver brakes from 0.9 s: -5 m/s^2, 0.1 s before the lead appears."""
    return -5.0 if t >= 0.9 else 0.0


def _ego_speed(t: float) -> float:
    return 25.0 + (-5.0 * (t - 0.9) if t >= 0.9 else 0.0)


def _ego_pos(t: float) -> float:
    return 25.0 * t + (-2.5 * (t - 0.9) ** 2 if t >= 0.9 else 0.0)


def _inputs(t: float) -> Inputs:
    visible = t >= T_LEAD_S - 1e-9
    # The radar's newest sample at t: taken at the last multiple of its period, seen
    # LATENCY_S later; the values are those of its instant.
    k = math.floor((t - LATENCY_S) / RADAR_PERIOD_S + 1e-9)
    t_meas = k * RADAR_PERIOD_S
    gap = 60.0 + LEAD_SPEED_MPS * t_meas - _ego_pos(t_meas)
    return Inputs(
        lead_valid=visible,
        gap_m=gap if visible else 0.0,
        rel_speed_mps=LEAD_SPEED_MPS - _ego_speed(t_meas) if visible else 0.0,
        rel_accel_mps2=0.0,
        lead_sample_time_s=t_meas + LATENCY_S,
        ego_speed_mps=_ego_speed(t),
        ego_accel_mps2=_ego_accel(t),
        brake_pressure_mpa=0.0,
        road_grade_pct=0.0,
        wheel_speeds_radps=(0.0,) * 4,
        drive_torque_nm=0.0,
        accel_pedal_pct=0.0,
        brake_pedal=True,  # the driver's braking
        aeb_switch_on=True,
    )


def _first_lead_cycle(params: ControllerParams) -> tuple[float, ControllerState]:
    st = initial_state(params)
    k = 0
    while True:
        t = k * CYCLE_S
        st, _ = step(params, st, _inputs(t), t)
        if st.lead_inputs is not None:
            return t, st
        k += 1


def test_the_first_estimate_is_compensated_with_the_egos_known_motion() -> None:
    t, st = _first_lead_cycle(_params(0.0))
    assert st.lead_inputs is not None
    true_rel_speed = LEAD_SPEED_MPS - _ego_speed(t)
    # Without the ego's history the sample's relative speed (0.1 s old) was taken as the
    # present one: 0.5 m/s off (5 m/s^2 x 0.1 s, the ego slowed meanwhile).
    assert abs(st.lead_inputs.rel_speed_mps - true_rel_speed) < 0.01
    true_gap = 60.0 + LEAD_SPEED_MPS * t - _ego_pos(t)
    assert abs(st.lead_inputs.gap_m - true_gap) < 0.03


def test_the_accelerometer_low_pass_has_settled_when_the_lead_appears() -> None:
    tau_s = 0.1
    t, st = _first_lead_cycle(_params(tau_s))
    assert st.lead_inputs is not None
    a_f = 0.0  # the same low-pass, run over every cycle before and including this one
    for k in range(1, round(t / CYCLE_S) + 1):
        a_f += CYCLE_S / (tau_s + CYCLE_S) * (_ego_accel(k * CYCLE_S) - a_f)
    assert -4.0 < a_f < -2.5  # 0.1 s into the braking: about 1 - 1/e of -5
    # The lead's first acceleration estimate is 0 (its radar reports none): rel = 0 - a_f.
    assert abs(st.lead_inputs.rel_accel_mps2 - (0.0 - a_f)) < 1e-9


def test_a_lead_lost_then_found_again_restarts_its_filter_not_the_egos() -> None:
    params = _params(0.1)
    st = initial_state(params)
    restarts = []
    for k in range(round(3.0 / CYCLE_S)):
        t = k * CYCLE_S
        i = _inputs(t)
        if 1.5 <= t < 1.6:  # 0.1 s without the lead
            i = replace(i, lead_valid=False)
        st, _ = step(params, st, i, t)
        if 1.5 <= t < 1.6:
            assert st.estimate.filt is None and st.estimate.restarts == 0
            assert len(st.estimate.ego_hist) >= 4 * round(LATENCY_S / CYCLE_S)
        restarts.append(st.estimate.restarts)
    assert restarts[-1] == 1  # started afresh once after the gap, as a new lead
    assert st.lead_inputs is not None
    assert abs(st.lead_inputs.rel_speed_mps - (LEAD_SPEED_MPS - _ego_speed(3.0 - CYCLE_S))) < 0.05
