"""aebd on a real car's buses, in lockstep in process: the Toyota RAV4 (two channels, radar
tracks) and the Hyundai Kona EV (one channel, SCC11 lead) through their profiles; zones,
the car's commands, and the ICD's fault limits per profile."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from aebd.codec import CanFrame, load_database
from aebd.config import AebdConfig, parse_config
from aebd.icd import AebState, FaultFlags
from aebd.runtime.vehicle_inputs import (
    CAR_EGO_ACCEL_FILTER_S,
    TRACK_GAP_STD_M,
    TRACK_REL_SPEED_STD_MPS,
)
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec, TrackValues
from tests.runtime.vehicle_bench import TICK_S, Answer, CarBench

PROFILES = ["toyota_rav4_2017", "hyundai_kona_ev_2019"]
DB = load_database()


@pytest.fixture(params=PROFILES)
def bench(request: pytest.FixtureRequest) -> Iterator[CarBench]:
    b = CarBench(request.param)
    yield b
    b.close()


def _states(answers: list[Answer]) -> list[AebState]:
    return [AebState(a.status.state) for a in answers if a.status is not None]


def _settle(b: CarBench) -> None:
    answers = b.run(0.5)
    assert _states(answers)[-1] is AebState.STANDBY, _states(answers)


def test_steady_following_standby_and_the_cars_commands_every_tick(bench: CarBench) -> None:
    answers = bench.run(1.0)
    outputs = len(bench.profile.outputs)
    assert all(len(a.commands) == outputs for a in answers)  # every tick, every output
    assert [a.tick for a in answers if a.status is not None] == list(range(0, 500, 10))
    assert _states(answers)[-1] is AebState.STANDBY
    assert not any(c.active for a in answers for c in a.commands)


def test_closing_lead_partial_then_full_braking_in_the_cars_terms(bench: CarBench) -> None:
    _settle(bench)
    w = bench.world
    w.lead_gap_m = 40.0
    seen: list[AebState] = []
    peak_mpa = 0.0
    while w.lead_gap_m is not None and w.lead_gap_m > 8.0:  # the lead brakes at 6 m/s^2
        a = bench.step()
        w.lead_rel_speed_mps = max(w.lead_rel_speed_mps - 6.0 * TICK_S, -20.0)
        w.lead_gap_m += w.lead_rel_speed_mps * TICK_S
        if a.status is not None:
            seen.append(AebState(a.status.state))
        peak_mpa = max([peak_mpa, *(c.pressure_mpa for c in a.commands if c.active)])
    assert AebState.PARTIAL_RECOVERY in seen and AebState.FULL in seen, seen
    assert seen.index(AebState.PARTIAL_RECOVERY) < seen.index(AebState.FULL)
    assert peak_mpa > 5.0  # the paper's full braking, read back from the car's command


def _fault_within(b: CarBench, bit: int, seconds: float) -> float:
    for a in b.run(seconds):
        flags = b.cycle.fault_flags
        if flags & bit and b.cycle.last_outputs is not None:
            assert b.cycle.last_outputs.state is AebState.FAULT
            return a.tick * TICK_S
    raise AssertionError(f"no fault bit {bit:#x} within {seconds} s: {b.cycle.fault_flags:#x}")


def _recovers_within(b: CarBench, seconds: float) -> None:
    for _ in b.run(seconds):
        out = b.cycle.last_outputs
        if out is not None and out.state is AebState.STANDBY and b.cycle.fault_flags == 0:
            return
    raise AssertionError(f"still {b.cycle.fault_flags:#x} after {seconds} s")


def _lead_messages(b: CarBench) -> set[str]:
    tracks = b.profile.radar_tracks
    if tracks is not None:
        return set(tracks.message_names())
    lead = b.profile.inputs["lead_gap_m"].message
    assert lead is not None
    return {lead}


def test_silent_radar_is_fault_within_100_ms_and_recovers(bench: CarBench) -> None:
    _settle(bench)
    t0 = bench.tick * TICK_S
    if len(bench.profile.channels) > 1:
        bench.faults.silent_roles.add("radar")  # the whole radar channel goes quiet
    else:
        bench.faults.silent |= _lead_messages(bench)
    t = _fault_within(bench, int(FaultFlags.RADAR_STALE), 0.3)
    assert t - t0 <= 0.100 + 2 * TICK_S  # ICD: stale after 10 periods, at most 100 ms
    bench.faults.silent_roles.clear()
    bench.faults.silent.clear()
    _recovers_within(bench, 0.5)


def test_checksum_burst_invalidates_after_five_and_recovers(bench: CarBench) -> None:
    _settle(bench)
    victim = "KINEMATICS" if bench.profile.name.startswith("toyota") else "WHL_SPD11"
    period_s = bench.profile.messages[victim].period_s
    t0 = bench.tick * TICK_S
    bench.faults.corrupt.add(victim)
    t = _fault_within(bench, int(FaultFlags.MESSAGE_INVALID), 0.5)
    assert t - t0 <= 5 * period_s + 2 * TICK_S  # invalid at the fifth error
    bench.run(0.2)
    bench.faults.corrupt.clear()
    _recovers_within(bench, 10 * period_s + 0.05)  # at most ten good frames (count capped)


def test_frozen_counter_where_the_make_has_one(bench: CarBench) -> None:
    _settle(bench)
    toyota = bench.profile.name.startswith("toyota")
    # Toyota: TRACK_A_x's COUNTER in byte 0; Hyundai: WHL_SPD11's 4 bits over bytes 1 and 3
    victims = _lead_messages(bench) if toyota else {"WHL_SPD11"}
    period_s = max(bench.profile.messages[v].period_s for v in victims)
    t0 = bench.tick * TICK_S
    bench.faults.frozen |= victims
    t = _fault_within(bench, int(FaultFlags.MESSAGE_INVALID), 1.0)
    assert t - t0 <= 5 * period_s + 2 * TICK_S
    bench.faults.frozen.clear()
    _recovers_within(bench, 10 * period_s + 0.3)


@pytest.fixture
def toyota() -> Iterator[CarBench]:
    b = CarBench("toyota_rav4_2017")
    yield b
    b.close()


def test_one_lost_track_frame_is_no_fault_and_the_lead_is_kept(toyota: CarBench) -> None:
    """The lead's own slot (TRACK_A_0 on the bench) loses one frame, in one scan and then
    in another: the slot has no track for that scan (and the next, whose counter jumps),
    the lead coasts on its estimate, and the radar is not stale: no FAULT at any cycle."""
    _settle(toyota)
    period = round(toyota.profile.messages["TRACK_A_0"].period_s / TICK_S)
    gap_m = toyota.world.lead_gap_m
    assert gap_m is not None
    for _ in range(2):
        toyota.faults.lost.add("TRACK_A_0")
        for k in range(period + 250):  # exactly one frame of the slot is lost
            if k == period:
                toyota.faults.lost.clear()
            toyota.step()
            out, inputs = toyota.cycle.last_outputs, toyota.cycle.last_inputs
            assert out is not None and inputs is not None
            assert out.state is AebState.STANDBY and toyota.cycle.fault_flags == 0
            assert inputs.lead_valid and abs(inputs.gap_m - gap_m) < 0.5
    counts = toyota.cycle.inputs.receiver.counts("TRACK_A_0")  # type: ignore[attr-defined]
    assert counts["counter_errors"] == 2 and counts["error_count"] == 0


def test_a_lost_frame_in_every_scan_is_no_fault(toyota: CarBench) -> None:
    """Worse than udp_multicast: one of the 15 clutter-free slots lost in every scan for
    2 s, a different one each time. The radar stays fresh and no slot reaches five
    errors (each loss is one counter error, the good frames take it off again)."""
    _settle(toyota)
    period = round(toyota.profile.messages["TRACK_A_0"].period_s / TICK_S)
    names = [f"TRACK_A_{i}" for i in range(1, 16)]
    for k in range(40):
        toyota.faults.lost = {names[k % 15]}
        for _ in range(period):
            toyota.step()
            out = toyota.cycle.last_outputs
            assert out is not None and out.state is AebState.STANDBY, toyota.cycle.fault_flags
    toyota.faults.lost.clear()


def test_a_track_slot_checksum_burst_is_the_icds_invalid_message(toyota: CarBench) -> None:
    """Five bad checksums on one slot: that message is invalid, bit 5, FAULT (as any
    message on the ICD bus); back once its error count is at zero. Four: the first good
    frame after them is a counter error too (five errors): the same. Three: no fault."""
    period_s = toyota.profile.messages["TRACK_A_3"].period_s
    for burst, faults in ((3, False), (5, True)):
        _settle(toyota)
        toyota.faults.corrupt.add("TRACK_A_3")
        seen = []
        ticks = round(period_s / TICK_S)
        for k in range((burst + 1) * ticks):
            if k == burst * ticks:
                toyota.faults.corrupt.clear()
            toyota.step()
            seen.append(toyota.cycle.fault_flags)
        assert not any(f & int(FaultFlags.RADAR_STALE) for f in seen)
        assert any(f & int(FaultFlags.MESSAGE_INVALID) for f in seen) is faults, seen
        _recovers_within(toyota, 10 * period_s + 0.05)


def _estimator_on() -> AebdConfig:
    return parse_config({"estimator": {"accel_reported": False}}, source="<test>")


@pytest.mark.parametrize("name", PROFILES)
def test_one_estimator_for_the_lead_never_two_in_series(name: str) -> None:
    """The default configuration: the core's estimator supplies the relative acceleration
    (told the radar reports none, the tracks' noise, the accelerometer's low-pass, the car's
    defaults of docs/algorithm.md 10.5), and the stage passes the radar's own samples (the
    selected track's raw gap), not its filter's estimate. ``mode = "off"``: the stage's
    filter supplies it and the core's parameters are as configured. A key the
    configuration sets is kept."""
    off = CarBench(name, parse_config({"estimator": {"mode": "off"}}, source="<test>"))
    on = CarBench(name)
    try:
        params = off.cycle.config.controller
        assert off.cycle.inputs.core_params(params) is params  # type: ignore[attr-defined]
        est = on.cycle.inputs.core_params(on.cycle.config.controller).estimator  # type: ignore[attr-defined]
        assert est.active and not est.accel_reported
        assert (est.gap_std_m, est.rel_speed_std_mps, est.ego_accel_filter_s) == (
            TRACK_GAP_STD_M,
            TRACK_REL_SPEED_STD_MPS,
            CAR_EGO_ACCEL_FILTER_S,
        )
        assert (est.partial_max_jerk_mps3, est.partial_max_decel_mps2) == (0.0, 0.0)
        given = parse_config({"estimator": {"partial_max_jerk_mps3": 2.5}}, source="<test>")
        kept = on.cycle.inputs.core_params(given.controller, given.estimator_keys).estimator  # type: ignore[attr-defined]
        assert (kept.partial_max_jerk_mps3, kept.partial_max_decel_mps2) == (2.5, 0.0)
        for b in (off, on):
            b.world.lead_rel_speed_mps = -2.0
        raw: list[float] = []
        for _ in range(500):
            for b in (off, on):
                b.step()
                w = b.world
                assert w.lead_gap_m is not None
                w.lead_gap_m += w.lead_rel_speed_mps * TICK_S
            raw.append(on.world.lead_gap_m)
        got_off, got_on = off.cycle.last_inputs, on.cycle.last_inputs
        assert got_off is not None and got_on is not None
        assert got_off.lead_valid and got_on.lead_valid and not got_on.lead_new_object
        # the raw sample is one of the world's gaps (to the signal's resolution); the
        # filtered one carries the filter's own estimate
        assert min(abs(got_on.gap_m - g) for g in raw) < 0.05
        assert got_on.rel_accel_mps2 == 0.0  # the core's estimator supplies it
    finally:
        off.close()
        on.close()


def test_a_hand_over_to_another_object_is_flagged_for_the_estimator() -> None:
    """A car cuts in nearer (slot 5, 25 m) while slot 0 (60 m) is the lead: once it is
    confirmed, the selector hands over to another object, and that sample (only) carries
    ``lead_new_object``, as the first pick did."""
    profile = load_profile("toyota_rav4_2017")
    car = ProfileCodec(profile)
    config = _estimator_on()
    stage = vehicle_stages(config, DB, profile, transmitting=False, bus_clock=True)[0]
    stage.core_params(config.controller)
    seen = []
    for k in range(30):
        t = 0.05 * k
        speed = car.encode_sensor("SPEED", {"ego_speed_mps": 20.0})
        stage.on_frame(CanFrame(speed.frame_id, speed.data), t, speed.role)
        for i in range(16):
            if i == 0:
                track = TrackValues(0, 60.0, 0.0, 0.0, True, False)
            elif i == 5 and k >= 10:
                track = TrackValues(5, 25.0, 0.0, -1.0, True, k == 10)
            else:
                track = TrackValues(i, 0.0, 0.0, 0.0, False, False)
            f = car.encode_sensor(f"TRACK_A_{i}", {}, track)
            stage.on_frame(CanFrame(f.frame_id, f.data), t + 0.0002 * i, "radar")
        inputs = stage.inputs(t + 0.01)
        seen.append((inputs.lead_valid, round(inputs.gap_m, 1), inputs.lead_new_object))
    assert seen[9] == (True, 60.0, False)
    flagged = [k for k, (_v, _g, new) in enumerate(seen) if new]
    # the first pick (scan 2, after three reports) and the hand-over (three scans after the
    # new track appeared): one sample each
    assert flagged == [2, 12] and seen[12][1] == 25.0, seen
    assert seen[-1] == (True, 25.0, False)
