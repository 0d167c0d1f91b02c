"""The lead-state estimator (issue 15): lag, noise, latency, the ego as known input, restarts.

Figures measured with the defaults and the issue's noise configuration
(``estimator_figures.NOISY``) and stated in docs/algorithm.md 10; the bounds are about 20 %
above them (and the lag bounds at least one radar period).
"""

from __future__ import annotations

import itertools
import math
import random
from dataclasses import replace

import pytest

from aebd.core.lead_estimator import NO_ESTIMATE, estimate_lead
from aebd.core.params import LeadEstimatorParams

from .estimator_figures import CYCLE_S, NOISY, _run, noise_out, step_time_to_90_s, tracks

# rate -> (t90 with acceleration reported, t90 tracks) measured 0.01/0.126, 0.02/0.22,
# 0.05/0.30 s
T90_MAX_S = {500.0: (0.02, 0.16), 50.0: (0.04, 0.27), 20.0: (0.07, 0.36)}
# rate -> std of the estimated rel accel (m/s^2) for 0.1 m/s^2 in (tracks: no accel in;
# 0.05 m/s speed noise): measured 0.047/0.124, 0.077/0.173, 0.088/0.192
ACCEL_NOISE_MAX = {500.0: (0.056, 0.15), 50.0: (0.093, 0.21), 20.0: (0.105, 0.23)}


@pytest.mark.parametrize("rate_hz", [500.0, 50.0, 20.0])
def test_step_in_lead_acceleration_time_to_90_percent(rate_hz: float) -> None:
    acc, trk = T90_MAX_S[rate_hz]
    assert 0.0 <= step_time_to_90_s(NOISY, rate_hz) <= acc
    assert 0.0 < step_time_to_90_s(tracks(NOISY), rate_hz) <= trk


@pytest.mark.parametrize("rate_hz", [500.0, 50.0, 20.0])
def test_white_noise_in_noise_out(rate_hz: float) -> None:
    acc, trk = ACCEL_NOISE_MAX[rate_hz]
    gap, speed, accel = noise_out(NOISY, rate_hz)
    assert accel <= acc and speed < 0.05 and gap < 0.05  # every output quieter than its input
    assert noise_out(tracks(NOISY), rate_hz)[2] <= trk


def test_a_larger_jerk_density_is_faster_and_noisier() -> None:
    slow = replace(tracks(NOISY), jerk_psd_m2ps5=0.1)
    fast = replace(tracks(NOISY), jerk_psd_m2ps5=10.0)
    assert step_time_to_90_s(fast, 50.0) < step_time_to_90_s(slow, 50.0)
    assert noise_out(fast, 50.0)[2] > noise_out(slow, 50.0)[2]


def test_the_egos_own_braking_is_followed_at_once() -> None:
    """The ego steps to -8 m/s^2 (FULL) behind a steady lead, 20 Hz track radar: the
    estimated relative acceleration is +8 from the first cycle (the ego is a known input),
    where a filter of the relative motion would take its 0.3 s lag."""
    p = tracks(NOISY)
    times, out, truth = _run(p, 20.0, 2.0, lambda t: 0.0, ego_accel=lambda t: -8.0 * (t >= 1.0))
    after = [(o, tr) for t, o, tr in zip(times, out, truth, strict=True) if t >= 1.0]
    assert all(abs(o.rel_accel_mps2 - tr[2]) < 0.05 for o, tr in after[:50])
    assert all(abs(o.rel_speed_mps - tr[1]) < 0.05 for o, tr in after)


@pytest.mark.parametrize("latency_s", [0.02, 0.05])
def test_latency_is_compensated_when_stated(latency_s: float) -> None:
    """Lead braking at -6 m/s^2 from 1 s, samples ``latency_s`` late at 50 Hz: dated with
    the stated latency the estimate is the present; without, it is ``latency`` old."""
    lead = lambda t: -6.0 * (t >= 1.0)  # noqa: E731
    stated = replace(NOISY, latency_s=latency_s)
    times, out, truth = _run(stated, 50.0, 3.0, lead, latency_s=latency_s)
    _, out0, _ = _run(NOISY, 50.0, 3.0, lead, latency_s=latency_s)
    late = [i for i, t in enumerate(times) if t > 2.0]
    err = max(abs(out[i].rel_speed_mps - truth[i][1]) for i in late)
    err0 = max(abs(out0[i].rel_speed_mps - truth[i][1]) for i in late)
    assert err < 0.02
    assert err0 > 0.8 * 6.0 * latency_s  # the uncompensated lag of the speed, as expected


def test_prediction_between_samples_is_continuous() -> None:
    """At 20 Hz the estimated gap moves every cycle (no zero-order hold of the sample)."""
    _, out, truth = _run(NOISY, 20.0, 2.0, lambda t: -2.0)  # the lead brakes: gap closes
    gaps = [o.gap_m for o in out[500:]]
    assert all(b < a for a, b in itertools.pairwise(gaps))
    assert max(abs(o.gap_m - tr[0]) for o, tr in zip(out[500:], truth[500:], strict=True)) < 0.02


def _feed(p: LeadEstimatorParams, samples: list[tuple[float, float]]) -> list[float]:
    est = NO_ESTIMATE
    gaps = []
    for k, (gap, v) in enumerate(samples):
        t = k * CYCLE_S
        est, lead = estimate_lead(p, est, t, gap, v, 0.0, t, 20.0, 0.0)
        gaps.append(lead.gap_m)
    assert est.restarts >= 1
    return gaps


def test_a_cut_in_restarts_the_filter_at_the_new_gap() -> None:
    samples = [(40.0, 0.0)] * 200 + [(15.0, -5.0)] * 10
    gaps = _feed(NOISY, samples)
    assert abs(gaps[200] - 15.0) < 1e-9  # taken at once, not slewed from 40 m
    wide = replace(NOISY, restart_gap_m=50.0)
    assert _feed(wide, samples)[200] > 20.0  # without the gate: slewed (the test can fail)


def test_a_sample_seen_again_is_not_a_new_measurement() -> None:
    est = NO_ESTIMATE
    est, _ = estimate_lead(NOISY, est, 0.0, 30.0, -1.0, 0.0, 0.0, 20.0, 0.0)
    first = est.filt
    est, lead = estimate_lead(NOISY, est, 0.002, 30.0, -1.0, 0.0, 0.0, 20.0, 0.0)
    assert est.filt is first  # predicted only
    assert math.isclose(lead.gap_m, 30.0 - 0.002, abs_tol=1e-12)


def _braking_ego(
    p: LeadEstimatorParams,
    speed_error_mps2: float = 0.0,
    accel_bias_mps2: float = 0.0,
    accel_noise_mps2: float = 0.0,
) -> list[tuple[float, float, float]]:
    """A steady lead 30 m ahead of an ego braking at -5 m/s^2 from 1 s, 20 Hz samples of the
    true gap and relative speed (no acceleration reported). The ego's speed signal drifts
    from the truth at ``speed_error_mps2`` while it brakes (wheels slipping); its
    accelerometer reads the truth plus a bias and white noise. Per cycle from 1.5 s:
    (true relative acceleration, estimated one, estimated lead acceleration)."""
    rnd = random.Random(5)
    est = NO_ESTIMATE
    gap, v_l, v_e = 30.0, 20.0, 20.0
    sample = (gap, 0.0, 0.0, 0.0)
    out = []
    for k in range(round(3.0 / CYCLE_S)):
        t = k * CYCLE_S
        a_e = -5.0 if t >= 1.0 else 0.0
        if k % 25 == 0:
            sample = (gap, v_l - v_e, 0.0, t)
        v_signal = v_e + (speed_error_mps2 * (t - 1.0) if t >= 1.0 else 0.0)
        a_signal = a_e + accel_bias_mps2 + rnd.gauss(0.0, accel_noise_mps2)
        est, lead = estimate_lead(p, est, t, *sample, v_signal, a_signal)
        if t >= 1.5:
            out.append((-a_e, lead.rel_accel_mps2, lead.lead_accel_mps2))
        gap += (v_l - v_e) * CYCLE_S - 0.5 * a_e * CYCLE_S * CYCLE_S
        v_e += a_e * CYCLE_S
    return out


def test_the_odometry_integrates_the_accelerometer_not_a_slipping_wheel_speed() -> None:
    """The Kona's ego speed is its wheels' mean, which under braking runs 1-2 m/s^2 ahead of
    the car (slip): differenced, that reads as the lead braking. Integrated from the
    accelerometer, the lead's estimate stays at 0 and the relative acceleration at +5."""
    out = _braking_ego(tracks(NOISY), speed_error_mps2=-1.5)
    assert all(abs(lead) < 0.05 and abs(rel - true) < 0.05 for true, rel, lead in out)


def test_an_accelerometer_offset_cancels_in_the_relative_acceleration() -> None:
    """A 0.5 m/s^2 offset (pitch, grade, mounting) shows in the lead's estimated acceleration
    and in the ego's alike: the relative acceleration TTC* uses is the true one."""
    out = _braking_ego(tracks(NOISY), accel_bias_mps2=0.5)
    assert all(abs(lead - 0.5) < 0.05 and abs(rel - true) < 0.05 for true, rel, lead in out)


def test_the_ego_accel_low_pass_quiets_a_car_accelerometer() -> None:
    """1 m/s^2 of white accelerometer noise per 2 ms cycle: the 0.1 s low-pass of a car
    profile (ego_accel_filter_s) cuts the relative acceleration's noise by more than 5;
    the odometry integrates the raw signal, so the mean is still the truth."""

    def err_std(tau_s: float) -> tuple[float, float]:
        out = _braking_ego(replace(tracks(NOISY), ego_accel_filter_s=tau_s), accel_noise_mps2=1.0)
        errs = [rel - true for true, rel, _lead in out]
        mean = sum(errs) / len(errs)
        return mean, math.sqrt(sum((e - mean) ** 2 for e in errs) / len(errs))

    raw_mean, raw_std = err_std(0.0)
    mean, std = err_std(0.1)
    assert raw_std > 0.9 and std < raw_std / 5.0
    assert abs(mean) < 0.1 and abs(raw_mean) < 0.1
