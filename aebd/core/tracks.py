"""The lead from radar tracks: in-path target selection and its relative acceleration.

``select_lead(params, state, tracks, ego_speed_mps, yaw_rate_radps, now_s) -> (state,
selection)`` is pure (time passed in) and is called once per radar scan with every track
the radar reported in it (Toyota TSS-P: 16 TRACK_A slots at 20 Hz; Honda Nidec: 16).
The rules, their reasons and every parameter's default are in ``docs/tracks.md``:

1. VALID = 0 reports are ignored (the slot's memory is dropped; a lead whose slot goes
   invalid coasts as over a missed report, rule 5); NEW_TRACK = 1 starts the slot's history
   afresh; a slot not reported for ``track_timeout_s`` is forgotten.
2. A track is *confirmed* after ``confirm_samples`` consecutive valid reports.
3. The path corridor follows the ego's predicted path, a circle of curvature
   ``yaw_rate / ego_speed`` (yaw rate low-passed, with a dead band for the sensor's bias
   and resolution), straight without a yaw rate. A track is in the corridor when its
   lateral distance from the path is within ``enter_half_width_m`` (the current lead:
   ``keep_half_width_m``, the hysteresis).
   3b. A moving, closing track nearer than ``cut_in_max_range_m``, which the ego reaches
   within ``cut_in_horizon_s``, is in the path when it overlaps the ego's swept path
   (``swept_half_width_m + target_half_width_m``) now or, on its lateral speed toward the
   path (an alpha-beta tracker), when the ego reaches it; only while the path is settled
   (the two yaw filters agree within the dead band).
4. Stationary objects (ground speed ``|ego + rel_speed| < moving_speed_mps``) are not a lead
   unless the track was seen moving (``moving_confirm_samples`` reports) during its life,
   or it sat squarely in the path (``stationary_half_width_m``) for
   ``stationary_confirm_s`` and is nearer than ``stationary_max_range_m``. Overhead signs
   and bridges leave the radar's beam before they come that near, which is why they are
   never selected; roadside objects are outside the corridor. "Squarely in the path" holds
   for the paths of both the slow and a quick yaw filter (``yaw_fast_time_constant_s``):
   a car parked at a curve's entrance, dead ahead while the ego is on the straight, leaves
   the quick path as the ego turns in.
5. The lead is the nearest eligible track; the current lead is kept unless another is
   nearer by more than ``handover_margin_m``. When the lead's track misses a scan or is
   reported invalid, the lead coasts on the filter's prediction for at most ``max_coast_s``
   (unless another eligible track is nearer than the prediction by that margin, or, for an
   invalid slot, the same object is reported in another slot: the hand-over, rule 6).
6. Hand-over: a new lead whose gap and relative speed agree with the current estimate
   (``same_object_gap_m``, ``same_object_speed_mps``) is the same object reported in another
   slot (the Toyota radar does this): the filter continues. Otherwise the filter restarts
   from the new track, its acceleration from the track's own relative-speed slope: no spike.

The relative acceleration is estimated by :mod:`aebd.core.lead_filter`. Lateral distance is
positive to the left (ISO 8855); the yaw rate is positive turning left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

from aebd.core.lead_filter import (
    LeadFilterParams,
    LeadFilterState,
    init_filter,
    predict_to,
    update,
)

_isfinite = math.isfinite
_isnan = math.isnan
_exp = math.exp
_NAN: Final = math.nan
#: ``track_id`` of "no lead".
NO_TRACK: Final = -1


@dataclass(frozen=True, slots=True, init=False)
class RadarTrack:
    """One radar track report (one slot of one scan), decoded to SI units.

    ``lat_dist_m`` is positive to the left of the radar's axis. ``rel_speed_mps`` is the
    target's speed minus the ego's along the axis (negative: closing). ``valid`` and
    ``new_track`` are the radar's own flags.
    """

    track_id: int
    long_dist_m: float
    lat_dist_m: float
    rel_speed_mps: float
    valid: bool = True
    new_track: bool = False

    def __init__(
        self,
        track_id: int,
        long_dist_m: float,
        lat_dist_m: float,
        rel_speed_mps: float,
        valid: bool = True,
        new_track: bool = False,
    ) -> None:
        object.__setattr__(self, "track_id", track_id)
        object.__setattr__(self, "long_dist_m", long_dist_m)
        object.__setattr__(self, "lat_dist_m", lat_dist_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "new_track", new_track)


@dataclass(frozen=True, slots=True)
class TrackSelectorParams:
    """Thresholds of the track selector (units in the names; reasons in docs/tracks.md)."""

    #: consecutive valid reports before a track may be selected (3 = 0.1 s at 20 Hz)
    confirm_samples: int = 3
    #: a slot not reported for this long is forgotten (s)
    track_timeout_s: float = 0.3
    #: lateral distance from the predicted path within which a track enters the corridor (m)
    enter_half_width_m: float = 1.2
    #: ... and within which the current lead stays in it (m): the hysteresis
    keep_half_width_m: float = 1.9
    #: rule 3b, a car moving into the path: a moving, closing track nearer than this (m)
    #: may enter on its lateral position predicted to when the ego reaches it ...
    cut_in_max_range_m: float = 40.0
    #: ... if the ego reaches it within this (s; range / closing speed: ttc_emerg_s's 2 s)
    cut_in_horizon_s: float = 2.0
    #: ... from its lateral speed relative to the path, when that is toward the path and at
    #: least this (m/s; the track at least accel_init_span_s old) ...
    cut_in_min_lat_speed_mps: float = 0.5
    #: ... estimated by an alpha-beta tracker of its lateral distance from the path (the
    #: gains per report, dimensionless)
    lat_alpha: float = 0.5
    lat_beta: float = 0.2
    #: ... when the predicted centre is within the ego's swept half width (its half width and
    #: a margin, m) plus the target's half width (a car's, m): an overlap, not the centre
    swept_half_width_m: float = 1.1
    target_half_width_m: float = 0.9
    #: nearest and farthest longitudinal distance considered (m)
    min_range_m: float = 0.5
    max_range_m: float = 200.0
    #: ground speed above which a track is moving (m/s)
    moving_speed_mps: float = 3.0
    #: moving reports needed to mark a track as "seen moving" (for its whole life)
    moving_confirm_samples: int = 3
    #: a never-moving track must be this squarely in the path (m) ...
    stationary_half_width_m: float = 0.9
    #: ... for this long, continuously (s) ...
    stationary_confirm_s: float = 1.0
    #: ... and be nearer than this (m): overhead structures have left the beam by then
    stationary_max_range_m: float = 60.0
    #: ... and of that second, this long nearer than stationary_max_range_m (s): far ahead,
    #: "in the path" says only that the ego would get there if the road stayed straight.
    #: Off by default: 0.6 s removes the R 300 m curve-entrance case at 100 km/h and costs
    #: the stopped car in the lane at that speed (docs/tracks.md, rule 4)
    stationary_near_confirm_s: float = 0.0
    #: another track must be nearer than the current lead by this much to take over (m)
    handover_margin_m: float = 3.0
    #: the lead coasts on the filter prediction for at most this long without a report (s)
    max_coast_s: float = 0.15
    #: a new lead this close to the estimate (gap m, rel speed m/s) is the same object
    same_object_gap_m: float = 2.5
    same_object_speed_mps: float = 1.0
    #: time constant of the yaw-rate low-pass for the path curvature (s)
    yaw_time_constant_s: float = 2.0
    #: ... and of the quick one a stationary object must also be squarely in the path of
    #: (s): a turn-in at a curve's entrance moves the path within it (docs/tracks.md rule 4)
    yaw_fast_time_constant_s: float = 0.1
    #: yaw rates within this band are no turn (sensor bias and resolution, rad/s)
    yaw_deadband_radps: float = 0.01
    #: the ego speed used for the curvature is at least this (m/s)
    min_curvature_speed_mps: float = 3.0
    #: the predicted path's lateral offset is limited to this (m)
    max_path_offset_m: float = 6.0
    #: minimum time span of a track's own speed history to estimate its acceleration (s)
    accel_init_span_s: float = 0.3
    #: the acceleration estimated at a hand-over is clamped to +- this (m/s^2)
    accel_init_limit_mps2: float = 8.0
    #: the relative-acceleration estimator
    filter: LeadFilterParams = field(default_factory=LeadFilterParams)

    def __post_init__(self) -> None:
        for name in (
            "track_timeout_s",
            "enter_half_width_m",
            "keep_half_width_m",
            "max_range_m",
            "cut_in_max_range_m",
            "cut_in_horizon_s",
            "cut_in_min_lat_speed_mps",
            "swept_half_width_m",
            "target_half_width_m",
            "lat_alpha",
            "lat_beta",
            "moving_speed_mps",
            "stationary_half_width_m",
            "stationary_max_range_m",
            "max_coast_s",
            "same_object_gap_m",
            "same_object_speed_mps",
            "yaw_time_constant_s",
            "yaw_fast_time_constant_s",
            "min_curvature_speed_mps",
            "max_path_offset_m",
            "accel_init_span_s",
            "accel_init_limit_mps2",
        ):
            value = getattr(self, name)
            if not (_isfinite(value) and value > 0.0):
                raise ValueError(f"tracks.{name} must be finite and > 0, got {value!r}")
        for name in (
            "min_range_m",
            "stationary_confirm_s",
            "stationary_near_confirm_s",
            "handover_margin_m",
        ):
            value = getattr(self, name)
            if not (_isfinite(value) and value >= 0.0):
                raise ValueError(f"tracks.{name} must be finite and >= 0, got {value!r}")
        if not (self.lat_alpha <= 1.0 and self.lat_beta <= 2.0):
            raise ValueError("tracks.lat_alpha must be <= 1 and tracks.lat_beta <= 2")
        if not _isfinite(self.yaw_deadband_radps) or self.yaw_deadband_radps < 0.0:
            raise ValueError("tracks.yaw_deadband_radps must be finite and >= 0")
        if self.confirm_samples < 1 or self.moving_confirm_samples < 1:
            raise ValueError("tracks.confirm_samples and moving_confirm_samples must be >= 1")
        if self.keep_half_width_m < self.enter_half_width_m:
            raise ValueError("tracks.keep_half_width_m must be >= enter_half_width_m")
        if self.stationary_half_width_m > self.enter_half_width_m:
            raise ValueError("tracks.stationary_half_width_m must be <= enter_half_width_m")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("tracks.min_range_m must be < max_range_m")


@dataclass(frozen=True, slots=True, init=False)
class TrackMemory:
    """What the selector remembers of one slot since its track began.

    ``in_path_since_s`` is when the track last entered the stationary (squarely in path)
    band, NaN while outside it; ``near_since_s`` the same, counted only while the track is
    also nearer than ``stationary_max_range_m``. ``anchor_*`` and ``mid_*`` are two older
    samples of the relative speed (the anchor one to two ``accel_init_span_s`` old once the
    track is that old), for the track's own acceleration at a hand-over. ``path_dy_m`` and
    ``lat_speed_mps`` are the alpha-beta tracker's lateral distance from the path and its
    rate (rule 3b).
    """

    track_id: int
    last_t_s: float
    hits: int
    moving_hits: int
    long_dist_m: float
    lat_dist_m: float
    rel_speed_mps: float
    in_path_since_s: float
    near_since_s: float
    anchor_t_s: float
    anchor_rel_speed_mps: float
    mid_t_s: float
    mid_rel_speed_mps: float
    path_dy_m: float
    lat_speed_mps: float

    def __init__(
        self,
        track_id: int,
        last_t_s: float,
        hits: int,
        moving_hits: int,
        long_dist_m: float,
        lat_dist_m: float,
        rel_speed_mps: float,
        in_path_since_s: float,
        near_since_s: float,
        anchor_t_s: float,
        anchor_rel_speed_mps: float,
        mid_t_s: float,
        mid_rel_speed_mps: float,
        path_dy_m: float,
        lat_speed_mps: float,
    ) -> None:
        object.__setattr__(self, "track_id", track_id)
        object.__setattr__(self, "last_t_s", last_t_s)
        object.__setattr__(self, "hits", hits)
        object.__setattr__(self, "moving_hits", moving_hits)
        object.__setattr__(self, "long_dist_m", long_dist_m)
        object.__setattr__(self, "lat_dist_m", lat_dist_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "in_path_since_s", in_path_since_s)
        object.__setattr__(self, "near_since_s", near_since_s)
        object.__setattr__(self, "anchor_t_s", anchor_t_s)
        object.__setattr__(self, "anchor_rel_speed_mps", anchor_rel_speed_mps)
        object.__setattr__(self, "mid_t_s", mid_t_s)
        object.__setattr__(self, "mid_rel_speed_mps", mid_rel_speed_mps)
        object.__setattr__(self, "path_dy_m", path_dy_m)
        object.__setattr__(self, "lat_speed_mps", lat_speed_mps)


@dataclass(frozen=True, slots=True, init=False)
class TrackSelectorState:
    """Selector state between scans: per-slot memories, the lead and its filter.

    ``lead_id`` is :data:`NO_TRACK` without a lead; ``lead_t_s`` is the time of the lead's
    last report; ``lead_filter`` outlives a lost lead by ``track_timeout_s`` (to recognise
    the object in another slot); ``lead_changes`` counts hand-overs to a different object
    (id swaps of one object are not counted); ``yaw_f_radps`` is the low-passed yaw rate,
    ``yaw_fast_radps`` the quickly low-passed one (stationary objects, rule 4).
    """

    memories: tuple[TrackMemory, ...] = ()
    lead_id: int = NO_TRACK
    lead_t_s: float = _NAN
    lead_filter: LeadFilterState | None = None
    lead_changes: int = 0
    yaw_f_radps: float = 0.0
    t_s: float = _NAN
    yaw_fast_radps: float = 0.0

    def __init__(
        self,
        memories: tuple[TrackMemory, ...] = (),
        lead_id: int = NO_TRACK,
        lead_t_s: float = _NAN,
        lead_filter: LeadFilterState | None = None,
        lead_changes: int = 0,
        yaw_f_radps: float = 0.0,
        t_s: float = _NAN,
        yaw_fast_radps: float = 0.0,
    ) -> None:
        object.__setattr__(self, "memories", memories)
        object.__setattr__(self, "lead_id", lead_id)
        object.__setattr__(self, "lead_t_s", lead_t_s)
        object.__setattr__(self, "lead_filter", lead_filter)
        object.__setattr__(self, "lead_changes", lead_changes)
        object.__setattr__(self, "yaw_f_radps", yaw_f_radps)
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "yaw_fast_radps", yaw_fast_radps)


INITIAL_SELECTOR_STATE: Final = TrackSelectorState()


@dataclass(frozen=True, slots=True, init=False)
class LeadSelection:
    """The lead for this scan. ``reason`` says why (see :func:`select_lead`).

    ``gap_m``, ``rel_speed_mps`` and ``rel_accel_mps2`` are the filter's estimates at
    ``sample_time_s`` (NaN without a lead); ``track_id`` is :data:`NO_TRACK` without one.
    ``path_offset_m`` is the corridor centre's lateral offset at the lead's distance.
    """

    lead_valid: bool
    gap_m: float
    rel_speed_mps: float
    rel_accel_mps2: float
    track_id: int
    sample_time_s: float
    reason: str
    path_offset_m: float = 0.0

    def __init__(
        self,
        lead_valid: bool,
        gap_m: float,
        rel_speed_mps: float,
        rel_accel_mps2: float,
        track_id: int,
        sample_time_s: float,
        reason: str,
        path_offset_m: float = 0.0,
    ) -> None:
        object.__setattr__(self, "lead_valid", lead_valid)
        object.__setattr__(self, "gap_m", gap_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "rel_accel_mps2", rel_accel_mps2)
        object.__setattr__(self, "track_id", track_id)
        object.__setattr__(self, "sample_time_s", sample_time_s)
        object.__setattr__(self, "reason", reason)
        object.__setattr__(self, "path_offset_m", path_offset_m)


def _no_lead(now_s: float, reason: str) -> LeadSelection:
    return LeadSelection(False, _NAN, _NAN, _NAN, NO_TRACK, now_s, reason)


def path_offset_m(params: TrackSelectorParams, curvature_pm: float, long_dist_m: float) -> float:
    """Lateral offset (m, left positive) of the predicted path at ``long_dist_m``."""
    y = 0.5 * curvature_pm * long_dist_m * long_dist_m
    limit = params.max_path_offset_m
    if y > limit:
        return limit
    if y < -limit:
        return -limit
    return y


def path_curvature_pm(
    params: TrackSelectorParams, yaw_f_radps: float, ego_speed_mps: float
) -> float:
    """Curvature (1/m, left positive) of the path from a low-passed yaw rate.

    Yaw rates within ``yaw_deadband_radps`` are taken as straight driving (a gyro's bias
    and resolution, not a bend); outside it the yaw rate is used as it is.
    """
    band = params.yaw_deadband_radps
    yaw = yaw_f_radps
    if -band <= yaw <= band:
        return 0.0
    v = ego_speed_mps
    if not v > params.min_curvature_speed_mps:
        v = params.min_curvature_speed_mps
    return yaw / v


def _filtered_yaw(
    time_constant_s: float,
    previous_radps: float,
    previous_t_s: float,
    yaw_rate_radps: float | None,
    now_s: float,
) -> float:
    if yaw_rate_radps is None or not _isfinite(yaw_rate_radps):
        return 0.0  # no (usable) yaw rate: straight path
    dt = now_s - previous_t_s
    if not (dt > 0.0 and dt < 1.0):  # first scan, clock jump or a long pause: restart
        return yaw_rate_radps
    alpha = 1.0 - _exp(-dt / time_constant_s)
    return previous_radps + alpha * (yaw_rate_radps - previous_radps)


def _remember(
    params: TrackSelectorParams,
    old: TrackMemory | None,
    tr: RadarTrack,
    ego_speed_mps: float,
    curvature_pm: float,
    fast_curvature_pm: float,
    now_s: float,
) -> TrackMemory:
    ground = ego_speed_mps + tr.rel_speed_mps
    moving = ground > params.moving_speed_mps or ground < -params.moving_speed_mps
    half = params.stationary_half_width_m
    dy = tr.lat_dist_m - path_offset_m(params, curvature_pm, tr.long_dist_m)
    dy_fast = tr.lat_dist_m - path_offset_m(params, fast_curvature_pm, tr.long_dist_m)
    square = -half <= dy <= half and -half <= dy_fast <= half
    near = square and tr.long_dist_m <= params.stationary_max_range_m
    if old is None or tr.new_track:
        return TrackMemory(
            tr.track_id,
            now_s,
            1,
            1 if moving else 0,
            tr.long_dist_m,
            tr.lat_dist_m,
            tr.rel_speed_mps,
            now_s if square else _NAN,
            now_s if near else _NAN,
            now_s,
            tr.rel_speed_mps,
            now_s,
            tr.rel_speed_mps,
            dy,
            0.0,
        )
    since = old.in_path_since_s
    if not square:
        since = _NAN
    elif _isnan(since):  # just entered
        since = now_s
    near_since = old.near_since_s
    if not near:
        near_since = _NAN
    elif _isnan(near_since):
        near_since = now_s
    anchor_t, anchor_v = old.anchor_t_s, old.anchor_rel_speed_mps
    mid_t, mid_v = old.mid_t_s, old.mid_rel_speed_mps
    if now_s - mid_t >= params.accel_init_span_s:  # the anchor stays 1-2 spans old
        anchor_t, anchor_v = mid_t, mid_v
        mid_t, mid_v = now_s, tr.rel_speed_mps
    y, vy = old.path_dy_m, old.lat_speed_mps
    dt = now_s - old.last_t_s
    if dt > 0.0:  # the lateral alpha-beta tracker (rule 3b)
        y += vy * dt
        r = dy - y
        y += params.lat_alpha * r
        vy += params.lat_beta * r / dt
    return TrackMemory(
        tr.track_id,
        now_s,
        old.hits + 1,
        old.moving_hits + 1 if moving else old.moving_hits,
        tr.long_dist_m,
        tr.lat_dist_m,
        tr.rel_speed_mps,
        since,
        near_since,
        anchor_t,
        anchor_v,
        mid_t,
        mid_v,
        y,
        vy,
    )


def _entering(params: TrackSelectorParams, m: TrackMemory, dy_m: float, is_lead: bool) -> bool:
    """Rule 3b: a confirmed, moving, closing track near enough, which the ego reaches within
    ``cut_in_horizon_s``, is in the path when it overlaps the ego's swept path (its centre
    within ``swept_half_width_m`` plus ``target_half_width_m``) now, or will when the ego
    reaches it: its lateral distance predicted on its lateral speed toward the path (at
    least ``cut_in_min_lat_speed_mps``), or crossing the path. ``dy_m``: its lateral
    distance from the path now. The current lead has the corridor's hysteresis
    (``keep_half_width_m - enter_half_width_m``) on that width: a lateral speed read a
    little lower for a scan does not drop it."""
    x = m.long_dist_m
    closing = -m.rel_speed_mps
    if not (x <= params.cut_in_max_range_m and closing > 0.0):
        return False
    if m.hits < params.confirm_samples or m.moving_hits < params.moving_confirm_samples:
        return False
    t = x / closing  # when the ego reaches it, at the present closing speed
    if t > params.cut_in_horizon_s:
        return False  # not soon: the corridor (rule 3) has time to take it
    overlap = params.swept_half_width_m + params.target_half_width_m
    if is_lead:
        overlap += params.keep_half_width_m - params.enter_half_width_m
    if -overlap <= dy_m <= overlap:  # its near edge is inside the ego's swept path now
        return True
    if m.last_t_s - m.anchor_t_s < params.accel_init_span_s:
        return False  # too young for a lateral speed
    lat_speed = m.lat_speed_mps
    if not (lat_speed * dy_m < 0.0 and abs(lat_speed) >= params.cut_in_min_lat_speed_mps):
        return False  # not moving toward the path (or too slowly to tell from noise)
    dy_pred = dy_m + lat_speed * t
    if dy_pred * dy_m <= 0.0:  # crosses the path's centre line before the ego gets there
        return True
    return -overlap <= dy_pred <= overlap


def _eligible(
    params: TrackSelectorParams,
    m: TrackMemory,
    is_lead: bool,
    lead_pred: LeadFilterState | None,
    curvature_pm: float,
    now_s: float,
    path_settled: bool = False,
) -> bool:
    """Whether a track may be the lead in this scan: reported now, in range, inside the
    corridor (the entering width, the keeping width for the lead: rule 3), and confirmed by
    its own history (rules 2 and 4) or, inside the keeping width, where the lead's filter
    predicts the lead's object (``lead_pred``; rule 7)."""
    if m.last_t_s != now_s:
        return False
    x = m.long_dist_m
    if not (params.min_range_m <= x <= params.max_range_m):
        return False
    dy = m.lat_dist_m - path_offset_m(params, curvature_pm, x)
    keep = params.keep_half_width_m
    inside_keep = -keep <= dy <= keep
    if inside_keep and lead_pred is not None and _near(params, lead_pred, m):
        return True
    if path_settled and _entering(params, m, dy, is_lead):
        return True
    if not inside_keep:
        return False
    half = keep if is_lead else params.enter_half_width_m
    if not (-half <= dy <= half) or m.hits < params.confirm_samples:
        return False
    if m.moving_hits >= params.moving_confirm_samples:
        return True
    since = m.in_path_since_s
    near_since = m.near_since_s
    return (
        not _isnan(since)
        and not _isnan(near_since)
        and now_s - since >= params.stationary_confirm_s - 1e-9
        and now_s - near_since >= params.stationary_near_confirm_s - 1e-9
    )


def _track_accel_mps2(params: TrackSelectorParams, m: TrackMemory) -> tuple[float, float]:
    """A track's own relative acceleration from its speed history, and its std (m/s^2)."""
    span = m.last_t_s - m.anchor_t_s
    if span < params.accel_init_span_s:
        return 0.0, params.filter.init_accel_std_mps2
    a = (m.rel_speed_mps - m.anchor_rel_speed_mps) / span
    lim = params.accel_init_limit_mps2
    a = lim if a > lim else (-lim if a < -lim else a)
    std = 2.0 * params.filter.rel_speed_std_mps / span
    return a, std if std > 0.05 else 0.05


def select_lead(
    params: TrackSelectorParams,
    state: TrackSelectorState,
    tracks: Sequence[RadarTrack],
    ego_speed_mps: float,
    yaw_rate_radps: float | None,
    now_s: float,
) -> tuple[TrackSelectorState, LeadSelection]:
    """One radar scan: update the track memories, pick the lead, run its filter.

    ``reason`` of the selection: ``"same_lead"``, ``"new_lead"`` (a different object, the
    filter restarted), ``"id_swap"`` (the same object in another slot, the filter kept),
    ``"coast"`` (lead's report missing, prediction), ``"no_lead"``, ``"bad_ego_speed"``
    and ``"bad_time"`` (non-finite inputs: no lead, state kept). Never raises on values.
    """
    if not _isfinite(now_s) or (state.t_s == state.t_s and now_s < state.t_s):
        return state, _no_lead(now_s, "bad_time")
    if not _isfinite(ego_speed_mps):
        return state, _no_lead(now_s, "bad_ego_speed")
    yaw_f = _filtered_yaw(
        params.yaw_time_constant_s, state.yaw_f_radps, state.t_s, yaw_rate_radps, now_s
    )
    yaw_q = _filtered_yaw(
        params.yaw_fast_time_constant_s, state.yaw_fast_radps, state.t_s, yaw_rate_radps, now_s
    )
    kappa = path_curvature_pm(params, yaw_f, ego_speed_mps)
    kappa_q = path_curvature_pm(params, yaw_q, ego_speed_mps)
    # rule 3b only on a settled path: the two yaw filters agree within the dead band (a
    # turn-in or a heading correction moves the slow path across a track: no lateral speed)
    v_path = (
        ego_speed_mps
        if ego_speed_mps > params.min_curvature_speed_mps
        else (params.min_curvature_speed_mps)
    )
    settled = abs(kappa_q - kappa) * v_path <= params.yaw_deadband_radps

    old: dict[int, TrackMemory] = {m.track_id: m for m in state.memories}
    new: dict[int, TrackMemory] = {}
    for tr in tracks:
        if not tr.valid or tr.track_id in new:
            continue
        if not (
            _isfinite(tr.long_dist_m) and _isfinite(tr.lat_dist_m) and _isfinite(tr.rel_speed_mps)
        ):
            continue
        new[tr.track_id] = _remember(
            params, old.get(tr.track_id), tr, ego_speed_mps, kappa, kappa_q, now_s
        )
    reported = set(new)
    for tid, m in old.items():  # slots not reported in this scan: kept for a while
        if tid not in reported and now_s - m.last_t_s <= params.track_timeout_s:
            new[tid] = m
    # an explicitly invalid or restarted slot is not kept from the old memories
    for tr in tracks:
        if not tr.valid and tr.track_id in new and tr.track_id not in reported:
            del new[tr.track_id]

    lead_id = state.lead_id
    fp = params.filter
    filt = state.lead_filter
    # the lead's (or the just-lost lead's) filter predicted to now: a track of the same
    # object continues the lead's confirmation (a slot swap, a second reflection point)
    lead_pred = (
        predict_to(fp, filt, now_s)
        if filt is not None and now_s - state.lead_t_s <= params.track_timeout_s
        else None
    )
    best: TrackMemory | None = None
    current: TrackMemory | None = None
    for m in new.values():
        is_lead = m.track_id == lead_id
        if not _eligible(params, m, is_lead, lead_pred, kappa, now_s, settled):
            continue
        if is_lead:
            current = m
        if best is None or m.long_dist_m < best.long_dist_m:
            best = m
    if (
        current is not None
        and best is not None
        and (best.long_dist_m > current.long_dist_m - params.handover_margin_m)
    ):
        best = current

    memories = tuple(new[k] for k in sorted(new))
    # the lead's slot has no valid report in this scan (not reported, or reported invalid:
    # its memory is gone either way when invalid): the lead coasts on the prediction
    # unless another eligible track is nearer by the hand-over margin. An invalid report
    # ends the lead no sooner than a missing one: the radar moving the lead to another
    # slot reports the old one invalid and the new one's first frame invalid too, and
    # dropping the lead for that scan dropped a FULL braking 2 m behind the car (docs/
    # tracks.md, rule 1)
    lead_mem = new.get(lead_id)
    # (a slot reported invalid while the same object is reported valid in another: that is
    # the hand-over below, not a coast)
    swapped = best is not None and lead_pred is not None and _near(params, lead_pred, best)
    if (
        filt is not None
        and lead_id != NO_TRACK
        and (
            (lead_mem is not None and lead_mem.last_t_s != now_s)
            or (lead_mem is None and not swapped)
        )
        and now_s - state.lead_t_s <= params.max_coast_s + 1e-9
    ):
        pred = predict_to(fp, filt, now_s)
        if best is None or best.long_dist_m > pred.gap_m - params.handover_margin_m:
            out = TrackSelectorState(
                memories, lead_id, state.lead_t_s, filt, state.lead_changes, yaw_f, now_s, yaw_q
            )
            offset = path_offset_m(params, kappa, pred.gap_m)
            return out, LeadSelection(
                True,
                pred.gap_m,
                pred.rel_speed_mps,
                pred.rel_accel_mps2,
                lead_id,
                now_s,
                "coast",
                offset,
            )
    if best is None:
        # no lead; the last filter is kept (lead_t_s too) so that the same object coming
        # back under another slot within track_timeout_s is recognised (an id swap)
        keep = filt is not None and now_s - state.lead_t_s <= params.track_timeout_s
        out = TrackSelectorState(
            memories,
            NO_TRACK,
            state.lead_t_s if keep else _NAN,
            filt if keep else None,
            state.lead_changes,
            yaw_f,
            now_s,
            yaw_q,
        )
        return out, _no_lead(now_s, "no_lead")

    changes = state.lead_changes
    if best.track_id == lead_id and filt is not None:
        filt = update(fp, filt, now_s, best.long_dist_m, best.rel_speed_mps)
        reason = "same_lead"
    elif filt is not None and lead_pred is not None and _near(params, lead_pred, best):
        filt = update(fp, filt, now_s, best.long_dist_m, best.rel_speed_mps)
        reason = "id_swap"
    else:
        a0, a_std = _track_accel_mps2(params, best)
        filt = init_filter(fp, now_s, best.long_dist_m, best.rel_speed_mps, a0, a_std)
        reason = "new_lead"
        changes += 1
    out = TrackSelectorState(memories, best.track_id, now_s, filt, changes, yaw_f, now_s, yaw_q)
    offset = path_offset_m(params, kappa, best.long_dist_m)
    return out, LeadSelection(
        True,
        filt.gap_m,
        filt.rel_speed_mps,
        filt.rel_accel_mps2,
        best.track_id,
        now_s,
        reason,
        offset,
    )


def _near(params: TrackSelectorParams, pred: LeadFilterState, m: TrackMemory) -> bool:
    dg = m.long_dist_m - pred.gap_m
    dv = m.rel_speed_mps - pred.rel_speed_mps
    return (
        -params.same_object_gap_m <= dg <= params.same_object_gap_m
        and -params.same_object_speed_mps <= dv <= params.same_object_speed_mps
    )


def predict_lead(
    params: TrackSelectorParams, state: TrackSelectorState, now_s: float
) -> LeadSelection:
    """The lead at a control cycle between radar scans: the filter's prediction to ``now_s``.

    For a control loop faster than the radar (500 Hz against 20 Hz): the estimate of the last
    :func:`select_lead` extrapolated at constant relative acceleration. No lead without one,
    or when its last report is older than ``track_timeout_s`` (the radar has gone quiet:
    the runtime's staleness check is what reports that as a fault).
    """
    filt = state.lead_filter
    if filt is None or state.lead_id == NO_TRACK or not _isfinite(now_s):
        return _no_lead(now_s, "no_lead")
    if now_s - state.lead_t_s > params.track_timeout_s:
        return _no_lead(now_s, "stale")
    pred = predict_to(params.filter, filt, now_s)
    return LeadSelection(
        True,
        pred.gap_m,
        pred.rel_speed_mps,
        pred.rel_accel_mps2,
        state.lead_id,
        now_s,
        "predicted",
    )
