"""Table-style tests of the selection rules (docs/tracks.md), on the synthetic world."""

from __future__ import annotations

import math

import pytest

from aebd.core.tracks import (
    INITIAL_SELECTOR_STATE,
    NO_TRACK,
    RadarTrack,
    TrackSelectorParams,
    predict_lead,
    select_lead,
)

from .world import SCAN_S, Obj, World, first_time, ids

P = TrackSelectorParams()


def _stop_at_zero(slot: int) -> object:
    def each(w: World) -> None:
        for o in w.objs:
            if o.slot == slot and o.lat_speed_mps and abs(o.y_m) < 0.05:
                o.y_m, o.lat_speed_mps = 0.0, 0.0

    return each


def cut_in_latency_s(lat_speed_mps: float, params: TrackSelectorParams = P) -> float:
    """Time from the cutting-in car's centre entering the corridor to its selection."""
    far = Obj(1, 60.0, 0.0, 20.0)
    cutter = Obj(2, 25.0, -3.6, 20.0, lat_speed_mps=lat_speed_mps)
    w = World(20.0, [far, cutter], params=params)
    log = w.run(3.6 / lat_speed_mps + 1.0, _stop_at_zero(2))  # type: ignore[arg-type]
    t_sel = first_time(log, 2)
    assert t_sel is not None
    t_enter = (3.6 - params.enter_half_width_m) / lat_speed_mps
    return t_sel - t_enter


@pytest.mark.parametrize("lat_speed_mps", [0.3, 0.6, 1.0, 2.0])
def test_cut_in_is_selected_within_one_scan_of_entering_the_corridor(
    lat_speed_mps: float,
) -> None:
    latency = cut_in_latency_s(lat_speed_mps)
    assert -1e-9 <= latency <= SCAN_S + 1e-9


def test_cut_in_by_a_new_track_waits_for_confirmation() -> None:
    w = World(20.0, [Obj(1, 60.0, 0.0, 20.0), Obj(2, 20.0, 0.0, 20.0, visible=False)])
    w.run(1.0)
    w.objs[1].visible = True
    t_seen = w.t_s
    log = w.run(1.0)
    t_sel = first_time(log, 2)
    assert t_sel is not None
    assert t_sel - t_seen == pytest.approx((P.confirm_samples - 1) * SCAN_S)
    assert log[-1][1].reason == "same_lead"


def test_cut_out_hands_over_to_the_next_car_ahead() -> None:
    lead = Obj(1, 30.0, 0.0, 20.0)
    ahead = Obj(2, 70.0, 0.2, 18.0)
    w = World(20.0, [lead, ahead])
    log = w.run(2.0)
    assert set(ids(log[5:])) == {1}
    lead.lat_speed_mps = 1.0
    log = w.run(4.0)
    t_out = first_time(log, 2)
    assert t_out is not None
    # leaves at keep_half_width_m (hysteresis), not at enter_half_width_m
    assert lead.y_m > P.keep_half_width_m
    assert t_out == pytest.approx(2.0 + P.keep_half_width_m / 1.0, abs=SCAN_S + 1e-9)
    assert w.state.lead_changes == 2
    assert [s.reason for t, s in log if t == t_out] == ["new_lead"]


def test_hysteresis_keeps_a_lead_that_drifts_but_does_not_take_a_newcomer() -> None:
    w = World(20.0, [Obj(1, 30.0, 1.5, 20.0)])
    assert set(ids(w.run(1.0))) == {NO_TRACK}  # 1.5 m off: never enters
    w2 = World(20.0, [Obj(1, 30.0, 0.0, 20.0)])
    w2.run(1.0)
    w2.objs[0].y_m = 1.5
    assert set(ids(w2.run(1.0))) == {1}  # the lead stays (1.5 < keep 1.9)


@pytest.mark.parametrize(
    ("y_m", "x_m"),
    [(-5.5, 80.0), (6.0, 40.0), (-6.5, 20.0), (4.0, 100.0), (-2.0, 15.0)],
)
def test_stationary_roadside_objects_are_never_the_lead(y_m: float, x_m: float) -> None:
    lead = Obj(1, 50.0, 0.0, 18.0)
    post = Obj(2, x_m, y_m, 0.0)
    w = World(20.0, [lead, post])
    log = w.run(min(3.0, (x_m - 1.0) / 20.0))
    assert 2 not in ids(log)
    assert ids(log)[-1] == 1


def test_stationary_car_in_the_path_is_selected_after_the_in_path_persistence() -> None:
    """In the path from far off: taken as it comes within the stationary range (to the
    scan; stationary_near_confirm_s is 0 by default)."""
    car = Obj(1, 150.0, 0.1, 0.0)
    w = World(20.0, [car])
    log = w.run(6.0)
    t_sel = first_time(log, 1)
    assert t_sel is not None
    gap_at_selection = 150.0 - 20.0 * t_sel
    near = P.stationary_max_range_m - 20.0 * P.stationary_near_confirm_s
    assert gap_at_selection <= near + 1e-6
    assert gap_at_selection > near - 20.0 * SCAN_S - 1e-6
    assert all(s.track_id == 1 for t, s in log if t >= t_sel and 150.0 - 20.0 * t > 1.0)


NEAR_DWELL = TrackSelectorParams(stationary_near_confirm_s=0.6)


@pytest.mark.parametrize(
    ("radius_m", "params"), [(500.0, P), (1000.0, P), (300.0, NEAR_DWELL), (500.0, NEAR_DWELL)]
)
def test_a_parked_car_dead_ahead_at_a_curves_entrance_is_not_the_lead(
    radius_m: float, params: TrackSelectorParams
) -> None:
    """NHTSA's classic: a car on the shoulder just inside a curve lies dead ahead of the ego
    while it is still on the straight. The ego turns in when the car is ``sqrt(2 R 3.65 m)``
    ahead (its yaw rate steps to v / R; the car, fixed on the ground, drifts right at
    ``yaw x`` in the radar's frame). Before the quick yaw filter: taken at 60 m (it had been
    in the path for seconds), kept by the slow filter's lag and braked for (tests/traffic).
    At R 300 m the turn-in comes only 47 m before the car: the default takes it on the
    straight (a stopped car in the lane is the same there), the in-range dwell does not."""
    v = 27.8
    turn_in_m = math.sqrt(2.0 * radius_m * 3.65)
    car = Obj(1, 150.0, 0.0, 0.0)
    w = World(v, [car], params=params)

    def turn(world: World) -> None:
        if car.x_m <= turn_in_m:
            world.yaw_rate_radps = v / radius_m
            car.lat_speed_mps = -world.yaw_rate_radps * car.x_m

    log = w.run((150.0 - 5.0) / v, turn)
    assert 1 not in ids(log)
    # the same car with the road going on straight is braked for
    straight = World(v, [Obj(1, 150.0, 0.0, 0.0)], params=params)
    assert 1 in ids(straight.run((150.0 - 5.0) / v))


def test_without_the_in_range_dwell_the_r300_entrance_is_taken_on_the_straight() -> None:
    """The default's known limit (docs/tracks.md): the car is dead ahead inside 60 m for
    13 m of straight before the turn-in, which no yaw rate can show."""
    v = 27.8
    turn_in_m = math.sqrt(2.0 * 300.0 * 3.65)
    car = Obj(1, 150.0, 0.0, 0.0)
    w = World(v, [car])

    def turn(world: World) -> None:
        if car.x_m <= turn_in_m:
            world.yaw_rate_radps = v / 300.0
            car.lat_speed_mps = -world.yaw_rate_radps * car.x_m

    t_sel = first_time(w.run((150.0 - 5.0) / v, turn), 1)
    assert t_sel is not None and 150.0 - v * t_sel > turn_in_m


def test_the_in_range_dwell_takes_a_stationary_car_that_much_nearer() -> None:
    car = Obj(1, 150.0, 0.1, 0.0)
    log = World(20.0, [car], params=NEAR_DWELL).run(6.0)
    t_sel = first_time(log, 1)
    assert t_sel is not None
    near = P.stationary_max_range_m - 20.0 * NEAR_DWELL.stationary_near_confirm_s
    assert near - 20.0 * SCAN_S - 1e-6 < 150.0 - 20.0 * t_sel <= near + 1e-6


def test_a_stationary_car_must_sit_in_the_path_long_enough() -> None:
    # appears at 40 m (inside the stationary range): selected after stationary_confirm_s
    w = World(10.0, [Obj(1, 40.0, -0.3, 0.0)])
    log = w.run(2.0)
    t_sel = first_time(log, 1)
    assert t_sel == pytest.approx(P.stationary_confirm_s, abs=1e-9)


def test_a_stationary_object_off_centre_is_not_taken_even_when_near() -> None:
    # within the corridor (1.1 < 1.2) but not squarely in path (> 0.9): a parked car's edge
    w = World(10.0, [Obj(1, 40.0, 1.1, 0.0)])
    assert set(ids(w.run(3.0))) == {NO_TRACK}


def test_a_lead_seen_moving_stays_the_lead_when_it_stops() -> None:
    lead = Obj(1, 30.0, 0.0, 15.0, accel_mps2=-5.0)
    w = World(10.0, [lead])
    log = w.run(4.0)
    assert lead.speed_mps == 0.0
    assert set(ids(log[3:])) == {1}


def test_overhead_sign_far_and_vanishing_is_never_the_lead() -> None:
    sign = Obj(1, 150.0, 0.0, 0.0)

    def vanish(w: World) -> None:
        if sign.x_m < 70.0:
            sign.visible = False

    w = World(25.0, [sign])
    log = w.run(6.0, vanish)
    assert set(ids(log)) == {NO_TRACK}


def test_new_track_flag_restarts_the_slot_history() -> None:
    lead = Obj(1, 30.0, 0.0, 20.0)
    w = World(20.0, [lead])
    w.run(1.0)
    # the slot now reports another object (NEW_TRACK): it must confirm again
    lead.x_m, lead.new_track = 45.0, True
    log = w.run(0.5)
    assert [s.track_id for _, s in log[: P.confirm_samples - 1]] == [NO_TRACK] * (
        P.confirm_samples - 1
    )
    assert log[P.confirm_samples - 1][1].track_id == 1
    assert log[P.confirm_samples - 1][1].reason == "new_lead"


def test_invalid_tracks_are_ignored_and_end_the_lead_as_a_missed_one() -> None:
    """An invalid report is never selected; the lead's slot going invalid ends the lead
    after the same coast as a missed report (``max_coast_s``), not at once."""
    ghost = Obj(2, 20.0, 0.0, 20.0, valid=False)
    lead = Obj(1, 40.0, 0.0, 20.0)
    w = World(20.0, [ghost, lead])
    log = w.run(1.0)
    assert 2 not in ids(log)
    lead.valid = False
    log = w.run(0.3)
    coast = round(P.max_coast_s / SCAN_S)
    assert [s.reason for _, s in log[:coast]] == ["coast"] * coast
    assert set(ids(log[coast:])) == {NO_TRACK}
    # and it must confirm again afterwards: the invalid report dropped its memory
    lead.valid = True
    log = w.run(0.3)
    assert ids(log)[: P.confirm_samples - 1] == [NO_TRACK] * (P.confirm_samples - 1)


def test_a_lead_moved_to_a_new_slot_whose_first_report_is_invalid_is_never_dropped() -> None:
    """The radar moves the lead to another slot: the old slot reports invalid and the new
    one's first frame is invalid too (as on the RAV4). The lead coasts over that scan and
    the new slot continues it (an id swap): no scan without a lead, the filter kept. In
    traffic (seed 1920825775, docs/traffic.md) the one scan without a lead ended a FULL
    braking 2.1 m behind the car, closing at 5.7 m/s."""
    a = Obj(3, 30.0, 0.0, 15.0, accel_mps2=-6.0)
    w = World(20.0, [a])
    w.run(1.0)
    changes = w.state.lead_changes
    b = Obj(9, a.x_m, a.y_m, a.speed_mps, accel_mps2=-6.0, valid=False, new_track=True)
    a.valid = False
    w.objs.append(b)
    first = w.run(SCAN_S)
    b.valid = True
    w.objs.remove(a)
    log = first + w.run(0.3)
    assert all(s.lead_valid for _, s in log), [s.reason for _, s in log]
    assert log[0][1].reason == "coast" and log[1][1].reason == "id_swap"
    assert {s.track_id for _, s in log[1:]} == {9} and w.state.lead_changes == changes


def test_missed_report_coasts_then_drops() -> None:
    lead = Obj(1, 40.0, 0.0, 18.0)
    w = World(20.0, [lead])
    w.run(1.0)
    lead.visible = False
    log = w.run(0.5)
    coast = [s for _, s in log if s.reason == "coast"]
    assert len(coast) == round(P.max_coast_s / SCAN_S)
    assert all(s.lead_valid and s.track_id == 1 for s in coast)
    assert log[-1][1].reason == "no_lead"
    # the prediction moves with the closing speed
    assert coast[-1].gap_m < coast[0].gap_m


def test_id_swap_keeps_the_filter_and_is_not_a_lead_change() -> None:
    a = Obj(3, 40.0, 0.0, 15.0, accel_mps2=-2.0)
    w = World(20.0, [a])
    w.run(2.0)
    accel_before = w.log[-1][1].rel_accel_mps2
    changes = w.state.lead_changes
    # the radar moves the object to slot 9: slot 3 goes invalid, slot 9 starts
    b = Obj(9, a.x_m, a.y_m, a.speed_mps, accel_mps2=-2.0)
    a.valid = False
    w.objs.append(b)
    log = w.run(1.0)
    reasons = [s.reason for _, s in log if s.track_id == 9]
    assert reasons[0] == "id_swap"
    assert w.state.lead_changes == changes
    assert abs(log[P.confirm_samples - 1][1].rel_accel_mps2 - accel_before) < 0.5


def test_a_stationary_lead_moved_to_another_slot_stays_the_lead_without_a_gap() -> None:
    """The Toyota radar reassigns a stopped car to a new slot (flagged new) while the ego
    brakes towards it: the new slot carries the lead's confirmation on (it is where the
    lead's filter predicts it), instead of a full stationary_confirm_s without a lead."""
    car = Obj(4, 45.0, 0.1, 0.0)
    w = World(10.0, [car])
    w.run(1.5)
    assert w.log[-1][1].track_id == 4
    changes = w.state.lead_changes
    car.valid = False
    w.objs.append(Obj(11, car.x_m, car.y_m + 0.2, 0.0, new_track=True))
    log = w.run(1.0)
    assert all(s.lead_valid and s.track_id == 11 for _, s in log)
    assert log[0][1].reason == "id_swap"
    assert w.state.lead_changes == changes


def test_a_stationary_object_elsewhere_does_not_inherit_the_lead() -> None:
    """Only the lead's own object continues it: a stopped object 5 m beyond the lost lead
    (outside same_object_gap_m) waits for its own stationary_confirm_s."""
    car = Obj(4, 45.0, 0.1, 0.0)
    w = World(10.0, [car])
    w.run(1.5)
    car.valid = False
    w.objs.append(Obj(11, car.x_m + 5.0, 0.0, 0.0, new_track=True))
    log = w.run(1.5)
    t_new = first_time(log, 11)
    assert t_new is not None
    assert t_new - log[0][0] >= P.stationary_confirm_s - 1e-9
    # the lost lead coasts (its slot reported invalid), then nothing until 11 is confirmed
    coast = round(P.max_coast_s / SCAN_S)
    assert {s.reason for _, s in log[:coast]} == {"coast"}
    assert not any(s.lead_valid for t, s in log[coast:] if t < t_new)


def test_duplicate_slots_of_one_object_do_not_flip_the_lead() -> None:
    # the Toyota radar often reports one car in two slots with almost the same values
    w = World(20.0, [Obj(2, 30.0, 0.0, 18.0), Obj(8, 30.05, 0.04, 18.0)])

    def jitter(w: World) -> None:
        k = round(w.t_s / SCAN_S)
        w.objs[1].x_m = w.objs[0].x_m + (0.3 if k % 2 else -0.3)

    log = w.run(3.0, jitter)
    assert w.state.lead_changes == 1
    assert len(set(ids(log[P.confirm_samples :]))) == 1


def test_hand_over_to_another_object_restarts_the_filter_without_a_spike() -> None:
    near = Obj(1, 25.0, -0.2, 16.0, accel_mps2=-3.0)  # braking lead that turns off
    far = Obj(2, 60.0, 0.0, 20.0)  # steady car behind it: true rel accel 0
    w = World(20.0, [near, far])
    w.run(2.0)
    assert w.log[-1][1].rel_accel_mps2 < -2.0
    near.lat_speed_mps = -2.0
    log = w.run(3.0)
    after = [s for _, s in log if s.track_id == 2]
    assert after[0].reason == "new_lead"
    # the new lead's own history says 0 m/s^2: no carry-over of -3, no spike
    assert max(abs(s.rel_accel_mps2) for s in after) < 0.3
    assert after[0].gap_m == pytest.approx(far.x_m, abs=2.0)


def test_hand_over_estimates_the_new_lead_acceleration_from_its_own_history() -> None:
    near = Obj(1, 25.0, 0.0, 20.0)
    far = Obj(2, 70.0, 0.0, 20.0, accel_mps2=-2.0)  # braking car behind
    w = World(20.0, [near, far])
    w.run(1.5)
    near.lat_speed_mps = 3.0
    log = w.run(1.5)
    first = next(s for _, s in log if s.track_id == 2)
    assert first.reason == "new_lead"
    assert first.rel_accel_mps2 == pytest.approx(-2.0, abs=0.3)


@pytest.mark.parametrize(
    ("radius_m", "x"), [(300.0, 50.0), (-300.0, 50.0), (600.0, 70.0), (-1000.0, 80.0)]
)
def test_the_corridor_follows_the_yaw_rate(radius_m: float, x: float) -> None:
    v = 20.0
    yaw = v / radius_m
    y_lane = x * x / (2.0 * radius_m)  # the car ahead in the lane on the curve
    x2 = x - 10.0  # a car one lane over (inside or outside of the curve), nearer
    y_next = x2 * x2 / (2.0 * radius_m) - 3.6
    cars = [Obj(1, x, y_lane, v), Obj(2, x2, y_next, v)]
    w = World(v, cars, yaw_rate_radps=yaw)
    log = w.run(2.0)
    assert set(ids(log[P.confirm_samples :])) == {1}
    # with no yaw rate (straight corridor) the far car on the curve is not found
    straight = World(v, [Obj(1, x, y_lane, v)], yaw_rate_radps=None)
    if abs(y_lane) > P.enter_half_width_m:
        assert set(ids(straight.run(1.0))) == {NO_TRACK}


def test_yaw_rate_dead_band_keeps_a_biased_gyro_straight() -> None:
    w = World(20.0, [Obj(1, 70.0, 0.0, 20.0)], yaw_rate_radps=-0.009)
    log = w.run(2.0)
    assert all(s.path_offset_m == 0.0 for _, s in log)
    assert ids(log)[-1] == 1


def test_predict_lead_between_scans() -> None:
    w = World(20.0, [Obj(1, 40.0, 0.0, 15.0)])
    w.run(1.0)
    last = w.log[-1][1]
    mid = predict_lead(P, w.state, last.sample_time_s + 0.02)
    assert mid.lead_valid and mid.track_id == 1
    assert mid.gap_m == pytest.approx(last.gap_m + 0.02 * last.rel_speed_mps, abs=0.01)
    assert not predict_lead(P, w.state, last.sample_time_s + 1.0).lead_valid
    assert not predict_lead(P, INITIAL_SELECTOR_STATE, 0.0).lead_valid


def test_out_of_range_and_bad_inputs() -> None:
    st, sel = select_lead(P, INITIAL_SELECTOR_STATE, [], 20.0, None, 0.0)
    assert not sel.lead_valid and sel.reason == "no_lead"
    st2, sel = select_lead(P, st, [RadarTrack(1, 30.0, 0.0, 0.0)], math.nan, None, 0.05)
    assert sel.reason == "bad_ego_speed" and st2 is st
    _, sel = select_lead(P, st, [], 20.0, None, -1.0)
    assert sel.reason == "bad_time"
    far = World(20.0, [Obj(1, 250.0, 0.0, 20.0)])
    assert set(ids(far.run(1.0))) == {NO_TRACK}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("enter_half_width_m", 0.0),
        ("keep_half_width_m", 1.0),
        ("confirm_samples", 0),
        ("stationary_half_width_m", 1.5),
        ("max_coast_s", math.nan),
        ("min_range_m", 300.0),
        ("yaw_deadband_radps", -1.0),
    ],
)
def test_params_are_validated(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field.split("_")[0]):
        TrackSelectorParams(**{field: value})  # type: ignore[arg-type]


def test_a_missed_report_coasts_even_with_a_farther_car_in_the_corridor() -> None:
    lead = Obj(1, 30.0, 0.0, 18.0)
    far = Obj(2, 70.0, 0.0, 20.0)
    w = World(20.0, [lead, far])
    w.run(1.0)
    lead.visible = False
    log = w.run(P.max_coast_s)
    lead.visible = True
    log += w.run(0.5)
    assert set(ids(log)) == {1}
    assert [s.reason for _, s in log[: round(P.max_coast_s / SCAN_S)]] == ["coast"] * 3
    assert w.state.lead_changes == 1


def test_a_missed_report_does_not_hide_a_nearer_cut_in() -> None:
    lead = Obj(1, 40.0, 0.0, 20.0)
    w = World(20.0, [lead, Obj(2, 15.0, 0.0, 20.0, visible=False)])
    w.run(1.0)
    w.objs[1].visible = True
    w.run(0.1)  # the newcomer confirms (3 scans) ...
    lead.visible = False  # ... just as the lead's report goes missing
    sel = w.scan()
    assert sel.track_id == 2 and sel.reason == "new_lead"
