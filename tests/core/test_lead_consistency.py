"""Lead motion consistency (aebd.core.lead_consistency): pure, sample by sample."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from aebd.core.lead_consistency import (
    EMPTY_TRACK,
    LeadConsistencyParams,
    LeadTrack,
    TrackPoint,
    consistent,
    gate_lead,
    lead_for_core,
    update_track,
)
from aebd.physics.params import ParameterError

P = LeadConsistencyParams()
DT = 0.002


def feed(track: LeadTrack, samples: list[tuple[float, float, float]]) -> list[LeadTrack]:
    """(t, gap, rel_speed) samples in order; the track after each."""
    out = []
    for t, gap, v in samples:
        track = update_track(P, track, True, gap, v, 0.0, t)
        out.append(track)
    return out


def steady(n: int, gap0: float = 45.0, v: float = -3.0, t0: float = 0.0) -> list:
    return [(t0 + i * DT, gap0 + v * i * DT, v) for i in range(n)]


def test_a_steady_lead_is_confirmed_after_confirm_samples() -> None:
    tracks = feed(EMPTY_TRACK, steady(5))
    assert [t.confirmed for t in tracks] == [False, False, True, True, True]
    assert tracks[-1].rejected == 0


def test_one_forged_sample_is_rejected_and_the_real_lead_stays_confirmed() -> None:
    """The issue's phantom: gap 2 m right after 45 m, 2 ms later, closing at 20 m/s."""
    tracks = feed(EMPTY_TRACK, steady(50))
    t = 50 * DT
    forged = update_track(P, tracks[-1], True, 2.0, -20.0, 0.0, t)
    assert not forged.confirmed and forged.rejected == 1
    held = lead_for_core(P, forged)
    assert held is not None and held.gap_m == pytest.approx(45.0 - 3.0 * 49 * DT)
    back = update_track(P, forged, True, 45.0 - 3.0 * 51 * DT, -3.0, 0.0, t + DT)
    assert back.confirmed  # the outlier never replaced the track


def test_a_new_object_replaces_the_track_after_confirm_samples() -> None:
    """A real cut-in: 18 m at -8 m/s where the track was at 60 m: confirmed after three."""
    track = feed(EMPTY_TRACK, steady(20, gap0=60.0, v=0.0))[-1]
    t0 = 20 * DT
    new = feed(track, steady(4, gap0=18.0, v=-8.0, t0=t0))
    assert [t.confirmed for t in new] == [False, False, True, True]
    assert new[2].main is not None and new[2].main.gap_m == pytest.approx(18.0 - 16 * DT)


def test_without_a_confirmed_track_an_unconfirmed_sample_is_no_lead() -> None:
    track = update_track(P, EMPTY_TRACK, True, 2.0, -20.0, 0.0, 0.0)
    assert not track.confirmed and lead_for_core(P, track) is None


def test_a_held_sample_expires_after_max_sample_gap() -> None:
    track = feed(EMPTY_TRACK, steady(10))[-1]
    t = 9 * DT
    for i in range(1, 200):  # a stream of unrelated samples (3 m apart, never closing)
        track = update_track(P, track, True, 50.0 + 3.0 * i, 0.0, 0.0, t + i * DT)
        if i * DT <= P.max_sample_gap_s - 1e-9:
            assert lead_for_core(P, track) is not None
    assert lead_for_core(P, track) is None


def test_lead_valid_zero_and_non_finite_values_reset_the_track() -> None:
    track = feed(EMPTY_TRACK, steady(10))[-1]
    assert update_track(P, track, False, 0.0, 0.0, 0.0, 1.0).main is None
    assert update_track(P, track, True, math.nan, 0.0, 0.0, 1.0).main is None


def test_the_same_sample_again_changes_nothing() -> None:
    track = feed(EMPTY_TRACK, steady(3))[-1]
    assert update_track(P, track, True, 1.0, 1.0, 0.0, track.last_time_s) is track


def test_disabled_confirms_every_sample() -> None:
    off = LeadConsistencyParams(enabled=False)
    track = update_track(off, EMPTY_TRACK, True, 2.0, -20.0, 0.0, 0.0)
    assert track.confirmed


@given(
    decel=st.floats(min_value=0.0, max_value=12.0),
    ego_decel=st.floats(min_value=0.0, max_value=8.0),
    dt=st.sampled_from([0.002, 0.01, 0.02, 0.05]),
)
def test_any_physical_braking_stays_consistent(decel: float, ego_decel: float, dt: float) -> None:
    """Lead braking at up to 12 m/s^2 from a step (no jerk limit), the ego at up to 8:
    every sample fits, at every radar rate the ICD allows."""
    a_rel = -decel + ego_decel
    gap, v = 30.0, 0.0
    prev = TrackPoint(0.0, gap, v)
    for i in range(1, 40):
        t = i * dt
        v_new = v + a_rel * dt
        gap += 0.5 * (v + v_new) * dt
        v = v_new
        cur = TrackPoint(t, gap, v)
        assert consistent(P, prev, cur)
        prev = cur


@pytest.mark.parametrize(
    ("jump_gap_m", "jump_v_mps"),
    [(-43.0, 0.0), (0.0, -17.0), (-5.0, 0.0), (0.0, -2.0), (3.0, 3.0)],
)
def test_jumps_beyond_the_bounds_are_inconsistent(jump_gap_m: float, jump_v_mps: float) -> None:
    a = TrackPoint(0.0, 45.0, -3.0)
    b = TrackPoint(DT, 45.0 - 3.0 * DT + jump_gap_m, -3.0 + jump_v_mps)
    assert not consistent(P, a, b)


@pytest.mark.parametrize(
    ("field", "value"),
    [("confirm_samples", 0), ("gap_tolerance_m", -1.0), ("max_sample_gap_s", 0.0)],
)
def test_bad_parameters_are_rejected(field: str, value: object) -> None:
    with pytest.raises(ParameterError, match=field):
        LeadConsistencyParams(**{field: value})  # type: ignore[arg-type]


def _ghost_then(track: LeadTrack, t0: float, n: int, gap0: float, v: float) -> LeadTrack:
    """``n`` samples of a consistent ghost at ``gap0`` closing at ``v`` from ``t0`` (20 Hz)."""
    for i in range(n):
        track = update_track(P, track, True, gap0 + v * 0.05 * i, v, 0.0, t0 + 0.05 * i)
    return track


def test_a_ghost_confirmed_then_back_where_the_lead_was_is_retracted_at_once() -> None:
    """A ghost consistent over confirm_samples (at 20 Hz) becomes the lead; the next sample
    puts the object back on the track it displaced: that track is the lead again at once,
    ``retracted`` and ``switched`` (another object than the sample before)."""
    real = [(i * 0.05, 40.0 - 2.0 * i * 0.05, -2.0) for i in range(10)]
    track = feed(EMPTY_TRACK, real)[-1]
    ghost = _ghost_then(track, 0.5, 3, 8.0, -15.0)
    assert ghost.confirmed and ghost.switched and not ghost.retracted
    assert ghost.main is not None and ghost.main.gap_m == pytest.approx(8.0 - 15.0 * 0.1)
    assert ghost.displaced is not None and ghost.displaced.gap_m == pytest.approx(40.0 - 0.9)
    t = 0.5 + 0.15
    back = update_track(P, ghost, True, 40.0 - 2.0 * t, -2.0, 0.0, t)
    assert back.confirmed and back.retracted and back.switched
    assert back.main is not None and back.main.gap_m == pytest.approx(40.0 - 2.0 * t)
    assert back.displaced is None
    on = update_track(P, back, True, 40.0 - 2.0 * (t + 0.05), -2.0, 0.0, t + 0.05)
    assert on.confirmed and not on.retracted and not on.switched


def test_a_new_lead_that_vanishes_within_the_window_is_retracted() -> None:
    """Confirmed from nothing, then LEAD_VALID 0 within retract_window_s: retracted; the
    same after the window: a lead simply lost."""
    for lost_after_s, retracted in ((0.1, True), (P.retract_window_s + 0.1, False)):
        track = _ghost_then(EMPTY_TRACK, 0.0, 3, 10.0, -5.0)
        assert track.confirmed and track.switched
        n = round(lost_after_s / 0.05)
        track = _ghost_then(track, 0.15, n, 10.0 - 5.0 * 0.15, -5.0)
        gone = update_track(P, track, False, 0.0, 0.0, 0.0, 0.15 + 0.05 * n)
        assert gone.main is None and gone.retracted is retracted, lost_after_s


def test_a_real_cut_in_stays_the_lead_after_the_window() -> None:
    """A cut-in consistent past retract_window_s: the old lead's track is forgotten, so a
    sample where the old lead would be is no retraction but a candidate again."""
    real = [(i * 0.05, 60.0, 0.0) for i in range(10)]
    track = feed(EMPTY_TRACK, real)[-1]
    cut = _ghost_then(track, 0.5, 14, 18.0, -1.0)  # 0.65 s of a consistent cut-in
    assert cut.confirmed and cut.displaced is None
    old = update_track(P, cut, True, 60.0, 0.0, 0.0, 0.5 + 0.05 * 14)
    assert not old.confirmed and not old.retracted


def test_gate_lead_gives_the_core_only_confirmed_samples() -> None:
    """The one function every input path calls: the latest sample when confirmed, the
    confirmed track's last one while a jump is unconfirmed, nothing for a new object."""
    track = EMPTY_TRACK
    uses = []
    for i in range(4):
        track, use = gate_lead(P, track, True, 30.0 - 0.1 * i, -2.0, 0.0, 0.05 * i)
        uses.append(use)
    assert uses[:2] == [None, None] and uses[2] is not None and uses[2].time_s == 0.1
    track, use = gate_lead(P, track, True, 2.0, -20.0, 0.0, 0.2)  # one corrupted sample
    assert use is not None and use.time_s == 0.05 * 3 and use.gap_m == pytest.approx(29.7)
    same, again = gate_lead(P, track, True, 2.0, -20.0, 0.0, 0.2)  # the same sample again
    assert same is track and again == use
    track, use = gate_lead(P, track, True, 29.5, -2.0, 0.0, 0.25)
    assert use is not None and use.time_s == 0.25 and track.confirmed
    track, use = gate_lead(P, track, False, 0.0, 0.0, 0.0, 0.3)
    assert use is None and track.main is None


def test_a_preconfirmed_object_is_the_lead_at_once() -> None:
    """``preconfirmed`` (the path confirmed the object itself, e.g. its radar slot by this
    rule): a new lead from nothing, and another object replacing the track, are used at once
    and flagged ``switched``; the displaced track is kept for a retraction."""
    track, use = gate_lead(P, EMPTY_TRACK, True, 30.0, -2.0, 0.0, 0.0, preconfirmed=True)
    assert track.confirmed and track.switched and use is not None and use.gap_m == 30.0
    track = feed(track, [(0.05 * i, 30.0 - 0.1 * i, -2.0) for i in range(1, 4)])[-1]
    track, use = gate_lead(P, track, True, 12.0, -1.0, 0.0, 0.2, preconfirmed=True)
    assert track.confirmed and track.switched and use is not None and use.gap_m == 12.0
    assert track.displaced is not None and track.displaced.gap_m == pytest.approx(29.7)
    one = feed(EMPTY_TRACK, [(0.0, 30.0, -2.0)])[-1]
    plain, held = gate_lead(P, one, True, 12.0, -1.0, 0.0, 0.05)
    assert not plain.confirmed and held is None  # not preconfirmed: a candidate, no lead
