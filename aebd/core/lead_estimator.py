"""The lead-state estimator of the control core: radar samples -> the lead at ``now_s``.

One estimator for every radar (issue 15): the 3-state Kalman filter of
:mod:`aebd.core.lead_filter`, run on the *lead's own* motion with the ego's measured motion
as a known input. Per control cycle (:func:`estimate_lead`):

1. **Ego odometry.** The ego's speed change and position are integrated from its measured
   acceleration ``ego_accel_mps2`` (trapezoid per cycle, from ``ego_speed_mps`` at the first
   cycle) and kept over the assumed radar latency plus a margin
   (:data:`EGO_HISTORY_MARGIN_S`), so that the ego's motion at any recent instant is known
   (linear interpolation). Why the accelerometer and not the speed signal: a car's ego speed
   is often its wheels' (the Kona's: their mean), which under braking runs ahead of the car
   by the tyres' slip (0.75 m/s after 0.4 s at 5 m/s^2 in the Kona closed loop: the filter
   took it for the lead braking 1.9 m/s^2 harder than it did); an accelerometer's noise
   integrates away over a radar interval, and a constant offset of it (pitch, grade)
   appears in the lead's estimated acceleration and in the ego's alike, so it cancels in the
   relative acceleration TTC* uses.
2. **Dating.** A new radar sample (``lead_sample_time_s`` later than the last one) is dated
   ``lead_sample_time_s - latency_s`` (the ICD frame has no timestamp; the latency is a
   configuration value).
3. **Update.** The filter is predicted to that date (constant lead acceleration driven by
   white jerk; the ego's displacement and change of speed subtracted exactly) and corrected
   with the gap, the relative speed and, when the radar reports it, the relative
   acceleration plus the ego's acceleration at that date (a measurement of the lead's).
   A gap innovation beyond ``restart_gap_m`` (another object: a cut-in), samples further
   apart than ``max_sample_interval_s``, a first sample, or a sample said to be of another
   object (``new_object``: a radar-track hand-over, whose ``rel_accel_mps2`` is then the
   new object's own estimate, used as the first guess even where the radar reports no
   acceleration) (re)start the filter from the sample.
4. **Prediction to now.** Between samples and over the latency, the estimate is the filter
   predicted to ``now_s`` with the ego's measured motion since the sample's date:
   ``gap``, ``rel_speed``, and ``rel_accel = a_lead - ego_accel_mps2``.

TTC* gets the ego's acceleration as measured, or through a first-order low-pass
(``ego_accel_filter_s``, for a car's accelerometer; the odometry integrates it unfiltered).

With no lead (:func:`track_ego`) steps 1 and the low-pass go on and the lead's filter is
dropped: a lead that appears is dated and compensated with the ego's motion already known.

Why the lead's own acceleration and not the relative one: the ego's acceleration is
measured every cycle with little noise and changes far faster than any lead's (FULL is a
12 MPa step: about 8 m/s^2 in 0.1 s); a filter of the relative acceleration would have to be
tuned fast enough to follow the ego's own braking, and would then pass the radar's noise.

Pure: time passed in, plain floats, frozen slotted dataclasses with explicit ``__init__``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from aebd.core.lead_filter import (
    LeadFilterParams,
    LeadFilterState,
    correct_accel,
    correct_gap,
    correct_speed,
    init_filter,
    predict_to,
)
from aebd.core.params import LeadEstimatorParams

_NAN: Final = math.nan
#: Ego history kept beyond the latency (s): a sample stamped between two cycles still finds
#: the ego's motion on both sides of its date.
EGO_HISTORY_MARGIN_S: Final = 0.01
#: Hard cap on the ego history (entries of 4 floats); 0.2 s latency at 2 ms needs 105.
MAX_EGO_HISTORY: Final = 160
#: Standard deviations used for a declared-exact measurement when the filter is forced on
#: (``mode = "filter"``): the ICD resolutions (gap 0.02 m, speed 0.01 m/s, accel 0.01 m/s^2).
EXACT_GAP_STD_M: Final = 0.02
EXACT_SPEED_STD_MPS: Final = 0.01
EXACT_ACCEL_STD_MPS2: Final = 0.01


@dataclass(frozen=True, slots=True, init=False)
class LeadEstimate:
    """The estimator's memory between cycles.

    - ``filt``: the filter (third state: the lead's acceleration, m/s^2), dated at the last
      sample's date; None before the first sample.
    - ``sample_time_s``: receive time of the last sample used (nan: none).
    - ``ego_x_at_filt_m``, ``ego_v_at_filt_mps``: ego odometry at ``filt.t_s``.
    - ``ego_hist``: flattened ``(t_s, x_m, v_mps, a_mps2)`` of recent cycles, oldest first.
    - ``restarts``: how many times the filter (re)started (for tests and diagnostics).
    - ``ego_accel_f_mps2``: the ego's acceleration through ``ego_accel_filter_s`` at the
      newest history entry (nan: none yet).
    - ``fp``/``fp_of``: the filter's parameters and the estimator parameters they were
      built from (built once, not every cycle).
    """

    filt: LeadFilterState | None
    sample_time_s: float
    ego_x_at_filt_m: float
    ego_v_at_filt_mps: float
    ego_hist: tuple[float, ...]
    restarts: int
    fp: LeadFilterParams | None = None
    fp_of: LeadEstimatorParams | None = None
    ego_accel_f_mps2: float = _NAN

    def __init__(
        self,
        filt: LeadFilterState | None,
        sample_time_s: float,
        ego_x_at_filt_m: float,
        ego_v_at_filt_mps: float,
        ego_hist: tuple[float, ...],
        restarts: int,
        fp: LeadFilterParams | None = None,
        fp_of: LeadEstimatorParams | None = None,
        ego_accel_f_mps2: float = _NAN,
    ) -> None:
        object.__setattr__(self, "filt", filt)
        object.__setattr__(self, "sample_time_s", sample_time_s)
        object.__setattr__(self, "ego_x_at_filt_m", ego_x_at_filt_m)
        object.__setattr__(self, "ego_v_at_filt_mps", ego_v_at_filt_mps)
        object.__setattr__(self, "ego_hist", ego_hist)
        object.__setattr__(self, "restarts", restarts)
        object.__setattr__(self, "fp", fp)
        object.__setattr__(self, "fp_of", fp_of)
        object.__setattr__(self, "ego_accel_f_mps2", ego_accel_f_mps2)


NO_ESTIMATE: Final = LeadEstimate(None, _NAN, 0.0, 0.0, (), 0)


@dataclass(frozen=True, slots=True, init=False)
class LeadAtNow:
    """The estimated lead at ``now_s`` (relative quantities lead minus ego)."""

    gap_m: float
    rel_speed_mps: float
    rel_accel_mps2: float
    lead_accel_mps2: float

    def __init__(
        self, gap_m: float, rel_speed_mps: float, rel_accel_mps2: float, lead_accel_mps2: float
    ) -> None:
        object.__setattr__(self, "gap_m", gap_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "rel_accel_mps2", rel_accel_mps2)
        object.__setattr__(self, "lead_accel_mps2", lead_accel_mps2)


def filter_params(p: LeadEstimatorParams) -> LeadFilterParams:
    """The :class:`LeadFilterParams` of the estimator (exact measurements at the ICD
    resolution, so that a forced filter on exact data stays well conditioned)."""
    return LeadFilterParams(
        jerk_psd_m2ps5=p.jerk_psd_m2ps5,
        gap_std_m=p.gap_std_m if p.gap_std_m > 0.0 else EXACT_GAP_STD_M,
        rel_speed_std_mps=p.rel_speed_std_mps if p.rel_speed_std_mps > 0.0 else EXACT_SPEED_STD_MPS,
        init_accel_std_mps2=p.init_accel_std_mps2,
        max_dt_s=p.max_sample_interval_s,
    )


def _accel_var(p: LeadEstimatorParams) -> float:
    s = p.rel_accel_std_mps2 if p.rel_accel_std_mps2 > 0.0 else EXACT_ACCEL_STD_MPS2
    return s * s


def _push_ego(
    hist: tuple[float, ...], now_s: float, v_mps: float, a_mps2: float, keep_s: float
) -> tuple[float, ...]:
    """Append this cycle's ego sample: speed and position integrated from the acceleration
    by the trapezoid rule (the first entry takes the measured speed)."""
    n = len(hist)
    if n == 0:
        return (now_s, 0.0, v_mps, a_mps2)
    t_prev = hist[n - 4]
    if now_s <= t_prev:  # the same cycle again: keep the first
        return hist
    dt = now_s - t_prev
    v_prev = hist[n - 2]
    v = v_prev + 0.5 * (hist[n - 1] + a_mps2) * dt
    x = hist[n - 3] + 0.5 * (v_prev + v) * dt
    oldest = now_s - keep_s
    first = 0
    # keep at least one entry at or before ``oldest``, and the cap
    while first + 4 < n and (hist[first + 4] <= oldest or n - first >= 4 * MAX_EGO_HISTORY):
        first += 4
    if first:
        return hist[first:] + (now_s, x, v, a_mps2)  # noqa: RUF005
    return hist + (now_s, x, v, a_mps2)  # noqa: RUF005


def _ego_at(hist: tuple[float, ...], t_s: float) -> tuple[float, float, float]:
    """(position, speed, acceleration) of the ego at ``t_s``, interpolated in the history.

    Before the oldest entry: extrapolated from it at its speed; after the newest: the newest.
    """
    n = len(hist)
    k = n - 4
    if t_s >= hist[k]:
        return hist[k + 1], hist[k + 2], hist[k + 3]
    while k > 0 and hist[k] > t_s:
        k -= 4
    t0 = hist[k]
    if t_s <= t0:
        return hist[k + 1] + hist[k + 2] * (t_s - t0), hist[k + 2], hist[k + 3]
    t1 = hist[k + 4]
    w = (t_s - t0) / (t1 - t0)
    return (
        hist[k + 1] + w * (hist[k + 5] - hist[k + 1]),
        hist[k + 2] + w * (hist[k + 6] - hist[k + 2]),
        hist[k + 3] + w * (hist[k + 7] - hist[k + 3]),
    )


def _ego_accel(tau_s: float, est: LeadEstimate, now_s: float, a_mps2: float) -> float:
    """The ego's acceleration for TTC*: ``a_mps2`` through a first-order low-pass of time
    constant ``tau_s`` (0: as measured), from the value at the newest history entry."""
    hist = est.ego_hist
    n = len(hist)
    a_prev = est.ego_accel_f_mps2
    if not tau_s > 0.0 or n == 0 or a_prev != a_prev:
        return a_mps2
    dt = now_s - hist[n - 4]
    if not dt > 0.0:
        return a_prev
    return a_prev + dt / (tau_s + dt) * (a_mps2 - a_prev)


def _ego_cycle(
    p: LeadEstimatorParams, est: LeadEstimate, now_s: float, v_mps: float, a_mps2: float
) -> tuple[float, tuple[float, ...]]:
    """Every cycle's ego part, with a lead or not: (the low-passed acceleration for TTC*, the
    odometry with this cycle appended)."""
    a_ego = _ego_accel(p.ego_accel_filter_s, est, now_s, a_mps2)
    return a_ego, _push_ego(est.ego_hist, now_s, v_mps, a_mps2, p.latency_s + EGO_HISTORY_MARGIN_S)


def track_ego(
    p: LeadEstimatorParams,
    est: LeadEstimate,
    now_s: float,
    ego_speed_mps: float,
    ego_accel_mps2: float,
) -> LeadEstimate:
    """One cycle with no lead: the ego's odometry and its accelerometer's low-pass go on, the
    lead's filter is dropped (the next lead starts it afresh). So a lead that appears finds
    the ego's motion over the latency already known (its first sample is dated
    ``latency_s`` back: without the history the ego's change of speed since then was taken
    as zero, ``a * latency_s`` of relative speed) and the low-pass settled, instead of both
    starting from this cycle's raw sample. Inputs must be finite."""
    a_ego, hist = _ego_cycle(p, est, now_s, ego_speed_mps, ego_accel_mps2)
    return LeadEstimate(None, _NAN, 0.0, 0.0, hist, 0, est.fp, est.fp_of, a_ego)


def estimate_lead(
    p: LeadEstimatorParams,
    est: LeadEstimate,
    now_s: float,
    gap_m: float,
    rel_speed_mps: float,
    rel_accel_mps2: float,
    sample_time_s: float,
    ego_speed_mps: float,
    ego_accel_mps2: float,
    new_object: bool = False,
) -> tuple[LeadEstimate, LeadAtNow]:
    """One cycle with a valid lead (see the module docstring). Inputs must be finite.
    ``new_object`` matters only with a new sample."""
    fp = est.fp
    if fp is None or est.fp_of is not p:
        fp = filter_params(p)
    a_ego, hist = _ego_cycle(p, est, now_s, ego_speed_mps, ego_accel_mps2)
    filt = est.filt
    x_f = est.ego_x_at_filt_m
    v_f = est.ego_v_at_filt_mps
    restarts = est.restarts
    last = est.sample_time_s
    new_sample = last != last or sample_time_s > last
    if new_sample:
        t_m = sample_time_s - p.latency_s
        x_m, v_m, a_m = _ego_at(hist, t_m)
        z_a = rel_accel_mps2 + a_m  # the lead's own acceleration, if reported
        restart = (
            new_object or filt is None or not (0.0 <= t_m - filt.t_s <= p.max_sample_interval_s)
        )
        if filt is not None and not restart:
            dt = t_m - filt.t_s
            filt = predict_to(fp, filt, t_m, x_m - x_f - v_f * dt, v_m - v_f)
            restart = abs(gap_m - filt.gap_m) > p.restart_gap_m
        if restart or filt is None:
            if p.accel_reported:
                filt = init_filter(fp, t_m, gap_m, rel_speed_mps, z_a, math.sqrt(_accel_var(p)))
            elif new_object:  # the new object's own estimate (tracks: its speed's slope)
                filt = init_filter(fp, t_m, gap_m, rel_speed_mps, z_a)
            else:
                filt = init_filter(fp, t_m, gap_m, rel_speed_mps, 0.0)
            restarts += 1
        else:
            filt = correct_gap(filt, gap_m, fp.gap_std_m * fp.gap_std_m)
            filt = correct_speed(filt, rel_speed_mps, fp.rel_speed_std_mps * fp.rel_speed_std_mps)
            if p.accel_reported:
                filt = correct_accel(filt, z_a, _accel_var(p))
        x_f, v_f, last = x_m, v_m, sample_time_s
    if filt is None:  # unreachable (a first sample is always new); keeps the types honest
        filt = init_filter(fp, now_s, gap_m, rel_speed_mps, rel_accel_mps2 + a_ego)
        x_f, v_f = hist[len(hist) - 3], hist[len(hist) - 2]
    # Mean prediction to now (the covariance is not needed for the output).
    n = len(hist)
    x_now, v_now = hist[n - 3], hist[n - 2]
    dt = now_s - filt.t_s
    if dt < 0.0:
        dt = 0.0
    a_l = filt.rel_accel_mps2
    gap = filt.gap_m + dt * filt.rel_speed_mps + 0.5 * dt * dt * a_l - (x_now - x_f - v_f * dt)
    rel_v = filt.rel_speed_mps + dt * a_l - (v_now - v_f)
    new = LeadEstimate(filt, last, x_f, v_f, hist, restarts, fp, p, a_ego)
    return new, LeadAtNow(gap if gap > 0.0 else 0.0, rel_v, a_l - a_ego, a_l)
