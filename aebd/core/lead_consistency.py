"""Motion consistency of the radar lead: the core brakes only on a confirmed track.

One forged or corrupted RADAR_LEAD frame that passes CRC and COUNTER (gap 2 m right after
45 m, 2 ms earlier, closing fast) would otherwise command FULL at once. Production AEB
confirms a threat before braking hard; here each new radar sample (a new
``lead_sample_time_s``) is checked against the track of the samples before it:

* gap: ``|gap - (gap_prev + (v_prev + v) / 2 * dt)| <= gap_tolerance_m
  + max_rel_accel_mps2 * dt^2 / 2`` (the gap moves with the relative speed);
* relative speed: ``|v - v_prev| <= rel_speed_tolerance_mps + max_rel_accel_mps2 * dt``
  (a physical bound on the relative acceleration);
* a sample that does not fit the track starts (or continues) a *candidate* track; a
  candidate replaces the track once ``confirm_samples`` samples in a row fit it. A new lead
  (after LEAD_VALID 0, at start, or after ``max_sample_gap_s`` without a sample) is a
  candidate too.

:func:`lead_for_core` gives the control core the sample to work on: the latest one when it
is on a track confirmed over ``confirm_samples`` samples; otherwise the last sample of the
confirmed track, if there is one from the last ``max_sample_gap_s``, else no lead. An
unconfirmed sample starts no braking at all, partial included: a partial-braking plan is
computed from the sample that starts it and runs for ``recovery_time_s`` (a plan made on
"2 m, closing at 20 m/s" asks for the maximum pressure for 0.5 s, more than FULL). So a
single implausible sample commands nothing, the next consistent sample of the real lead is
used at once (the outlier never replaced the track), and a lead that brakes hard stays
consistent (its relative speed changes within the bound): no delay. The cost is on a *new*
object (a cut-in, a lead appearing): ``confirm_samples - 1`` radar samples before the core
sees it (4 ms at 500 Hz, 100 ms at 20 Hz with the default 3).

**One rule for every input path.** The ICD bus's RADAR_LEAD (:mod:`aebd.runtime.inputs`),
a car's radar tracks after the track selector and a car's own lead message (Hyundai SCC11,
both :mod:`aebd.runtime.vehicle_inputs`) each call :func:`gate_lead` on the lead sample they
found, whichever slot or message it came in; the core's estimator then only ever sees the
samples it lets through (an outlier's time is never a new sample for it).

**A FULL on an object that proves inconsistent ends at once.** A promoted candidate (or a
new lead confirmed from nothing) may still be a consistent ghost. For ``retract_window_s``
after it became the lead the track it displaced is kept: a sample that fits that displaced
track again (the next samples put the object back where it was) makes it the lead again at
once, and a lead that vanishes (no lead reported) in that window is gone as well. Either
way the track is *retracted* (``LeadTrack.retracted``, ``Inputs.lead_retracted``): the state
machine leaves FULL through the release (docs/algorithm.md 5.1) instead of holding FULL
until the relative speed turns positive, which it keeps for a confirmed lead.

What this cannot catch: a forged track that is itself consistent (a fake lead that
approaches at a physically possible rate, sent for ``confirm_samples`` samples or more) is
indistinguishable from a real one without message authentication (SecOC); neither can it
tell a real cut-in from a forged one, which it confirms after ``confirm_samples`` samples.

Pure: no clock, no I/O; time comes in as the sample times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Final

from aebd.physics.params import ParameterError

#: The track counts never go above this (a long track is just "confirmed").
_COUNT_CAP: Final = 1_000_000


@dataclass(frozen=True, slots=True)
class LeadConsistencyParams:
    """``[lead_consistency]`` in the configuration; see the module docstring."""

    enabled: bool = True
    gap_tolerance_m: float = 1.0  # radar gap noise (0.15 m sigma in noisy_radar) x 5, rounded up
    rel_speed_tolerance_mps: float = 0.5  # relative speed noise allowance per sample
    max_rel_accel_mps2: float = 20.0  # |d(rel speed)/dt|: ICD LEAD_REL_ACC range (2 g)
    confirm_samples: int = 3  # consistent samples before a new lead may command FULL
    max_sample_gap_s: float = 0.3  # a track older than this is lost: the next sample is new
    retract_window_s: float = 0.5  # a new lead that reverts or vanishes this soon: retracted

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"lead_consistency.{f.name}", value, "must be finite and >= 0")
        if not 1 <= self.confirm_samples <= 50:
            raise ParameterError(
                "lead_consistency.confirm_samples",
                self.confirm_samples,
                "must be in [1, 50] (1: no confirmation)",
            )
        if not self.max_sample_gap_s > 0.0:
            raise ParameterError(
                "lead_consistency.max_sample_gap_s", self.max_sample_gap_s, "must be > 0"
            )


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """One radar sample of a track: time (s, caller's clock), gap (m), lead minus ego speed
    (m/s) and acceleration (m/s^2, carried, not checked)."""

    time_s: float
    gap_m: float
    rel_speed_mps: float
    rel_accel_mps2: float = 0.0


@dataclass(frozen=True, slots=True)
class LeadTrack:
    """The established track, a candidate that did not fit it, and the latest verdict."""

    main: TrackPoint | None = None
    main_count: int = 0
    candidate: TrackPoint | None = None
    candidate_count: int = 0
    confirmed: bool = False  # the latest sample is on a track confirmed over N samples
    last_time_s: float = -math.inf
    rejected: int = 0  # samples that did not fit the established track, since start
    displaced: TrackPoint | None = None  # the confirmed track the lead replaced, kept a while
    displaced_count: int = 0
    lead_since_s: float = -math.inf  # when ``main`` became the confirmed lead
    switched: bool = False  # the latest sample is the first confirmed one of another object
    retracted: bool = False  # the latest sample retracted a new lead (reverted or vanished)


EMPTY_TRACK: Final = LeadTrack()


def consistent(p: LeadConsistencyParams, a: TrackPoint, b: TrackPoint) -> bool:
    """Whether sample ``b`` can follow ``a`` (``b`` later) by the bounds of ``p``."""
    dt = b.time_s - a.time_s
    if not dt > 0.0:
        return False
    a_max = p.max_rel_accel_mps2
    if abs(b.rel_speed_mps - a.rel_speed_mps) > p.rel_speed_tolerance_mps + a_max * dt:
        return False
    predicted = a.gap_m + 0.5 * (a.rel_speed_mps + b.rel_speed_mps) * dt
    return abs(b.gap_m - predicted) <= p.gap_tolerance_m + 0.5 * a_max * dt * dt


def update_track(
    p: LeadConsistencyParams,
    track: LeadTrack,
    lead_valid: bool,
    gap_m: float,
    rel_speed_mps: float,
    rel_accel_mps2: float,
    time_s: float,
    preconfirmed: bool = False,
) -> LeadTrack:
    """Account for the radar sample at ``time_s`` (the same sample again: no change).

    ``preconfirmed``: the input path has itself confirmed this sample's object over
    ``confirm_samples`` consistent reports (a radar track's own slot, by this same rule):
    a new object is then the lead at once, not after ``confirm_samples`` more samples."""
    if not time_s > track.last_time_s:  # not a new sample (or a clock going back: ignore)
        return track
    if not lead_valid or not (math.isfinite(gap_m) and math.isfinite(rel_speed_mps)):
        vanished = track.confirmed and time_s - track.lead_since_s <= p.retract_window_s
        return LeadTrack(last_time_s=time_s, rejected=track.rejected, retracted=vanished)
    n = p.confirm_samples
    s = TrackPoint(time_s, gap_m, rel_speed_mps, rel_accel_mps2)
    if not p.enabled:
        return LeadTrack(s, _COUNT_CAP, None, 0, True, time_s, track.rejected)
    main = track.main
    if main is None or time_s - main.time_s > p.max_sample_gap_s:
        first = n <= 1 or preconfirmed
        return LeadTrack(
            s,
            n if preconfirmed else 1,
            None,
            0,
            first,
            time_s,
            track.rejected,
            None,
            0,
            _since(first, time_s),
            first,
        )
    displaced = track.displaced
    if displaced is not None and time_s - displaced.time_s > p.retract_window_s:
        displaced = None
    dcount = track.displaced_count if displaced is not None else 0
    if consistent(p, main, s):
        count = min(track.main_count + 1, _COUNT_CAP)
        if preconfirmed and count < n:
            count = n
        cand = track.candidate
        if cand is not None and time_s - cand.time_s > p.max_sample_gap_s:
            cand = None
        ccount = track.candidate_count if cand is not None else 0
        now_confirmed = count == n  # a new lead, confirmed by this sample
        since = time_s if now_confirmed else track.lead_since_s
        return LeadTrack(
            s,
            count,
            cand,
            ccount,
            count >= n,
            time_s,
            track.rejected,
            displaced,
            dcount,
            since,
            now_confirmed,
        )
    rejected = track.rejected + 1
    if displaced is not None and consistent(p, displaced, s):
        # back where the displaced track predicts it: the new lead was not real
        count = min(dcount + 1, _COUNT_CAP)
        return LeadTrack(s, count, None, 0, True, time_s, rejected, None, 0, -math.inf, True, True)
    cand = track.candidate
    fits = (
        cand is not None and time_s - cand.time_s <= p.max_sample_gap_s and consistent(p, cand, s)
    )
    if fits or preconfirmed:
        ccount = n if preconfirmed else track.candidate_count + 1
        if ccount >= n:  # the candidate is confirmed: it is the lead now
            if track.main_count >= n:  # the confirmed track it replaces is kept a while
                displaced, dcount = main, track.main_count
            return LeadTrack(
                s, ccount, None, 0, True, time_s, rejected, displaced, dcount, time_s, True
            )
        return LeadTrack(
            main,
            track.main_count,
            s,
            ccount,
            False,
            time_s,
            rejected,
            displaced,
            dcount,
            track.lead_since_s,
        )
    first = n <= 1
    return LeadTrack(
        main,
        track.main_count,
        s,
        1,
        first,
        time_s,
        rejected,
        displaced,
        dcount,
        track.lead_since_s,
    )


def _since(confirmed: bool, time_s: float) -> float:
    return time_s if confirmed else -math.inf


def lead_for_core(p: LeadConsistencyParams, track: LeadTrack) -> TrackPoint | None:
    """When the latest sample is *not* confirmed: the sample the core should use instead
    (the confirmed track's last one, if not older than ``max_sample_gap_s``), or None for
    "no lead". Only meaningful while the radar reports a lead and the track is unconfirmed.
    """
    main = track.main
    if (
        main is not None
        and track.main_count >= p.confirm_samples
        and track.last_time_s - main.time_s <= p.max_sample_gap_s
    ):
        return main
    return None


def gate_lead(
    p: LeadConsistencyParams,
    track: LeadTrack,
    lead_valid: bool,
    gap_m: float,
    rel_speed_mps: float,
    rel_accel_mps2: float,
    time_s: float,
    preconfirmed: bool = False,
) -> tuple[LeadTrack, TrackPoint | None]:
    """The one lead-consistency rule of every input path: account for the lead sample an
    input path found (``time_s``: its sample time; the same sample again changes nothing)
    and give the sample the core is to use: the latest one if it is on a confirmed track,
    else the confirmed track's last one (:func:`lead_for_core`), else None (no lead). The
    returned track's ``switched`` and ``retracted`` flags describe that latest sample;
    ``preconfirmed`` as for :func:`update_track`."""
    track = update_track(
        p, track, lead_valid, gap_m, rel_speed_mps, rel_accel_mps2, time_s, preconfirmed
    )
    if not lead_valid or track.main is None:
        return track, None
    if track.confirmed:
        return track, track.main  # the latest sample, on the confirmed track
    return track, lead_for_core(p, track)
