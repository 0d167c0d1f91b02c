"""``[runtime] trigger = "radar"``: a cycle on the frame that completes a radar sample, the
regular cycle when a period passed without one, AEB_STATUS on its own grid (no timing
asserts: each test's deadline is seconds away, so a cycle that ran early ran on the event;
one that did not would run late and fail the counts)."""

from __future__ import annotations

import itertools
import time
import uuid
from collections.abc import Iterator

import can
import pytest

from aebd.codec import CanFrame, Encoder, RadarLead, WheelSpeeds, load_database
from aebd.config import AebdConfig, ConfigError, RuntimeConfig, parse_config
from aebd.icd import STATUS_ID
from aebd.runtime.bus import open_bus
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.monotonic import MonotonicLoop
from aebd.runtime.trigger import RadarTriggeredLoop, monotonic_loop
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec, TrackValues

DB = load_database()
R = 0.353
FAR_S = 5.0  # a deadline this far: a cycle before it was the event's


@pytest.fixture
def rig() -> Iterator[tuple[RadarTriggeredLoop, can.BusABC, Encoder]]:
    ch = f"aebd-trigger-{uuid.uuid4().hex}"
    daemon_bus = open_bus("virtual", ch, {}, None)
    peer = can.Bus(interface="virtual", channel=ch)
    loop = RadarTriggeredLoop(ControlCycle(AebdConfig(), DB), daemon_bus, offset_us=0)
    try:
        yield loop, peer, Encoder(DB)
    finally:
        daemon_bus.shutdown()
        peer.shutdown()


def _send(peer: can.BusABC, enc: Encoder, msg: object) -> None:
    f = enc.encode(msg)  # type: ignore[arg-type]
    peer.send(can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False))


def _far() -> int:
    return time.monotonic_ns() + int(FAR_S * 1e9)


def _ids(peer: can.BusABC) -> list[int]:
    out = []
    while (m := peer.recv(0.0)) is not None:
        out.append(m.arbitration_id)
    return out


def test_a_radar_lead_runs_the_cycle_at_once_with_the_frames_before_it(rig) -> None:  # type: ignore[no-untyped-def]
    loop, peer, enc = rig
    _send(peer, enc, WheelSpeeds(*(20.0 / R,) * 4))
    _send(peer, enc, RadarLead(True, 30.0, -2.0, 0.0))
    before = time.monotonic_ns()
    nxt = loop.run_once(_far())
    assert (loop.cycles, loop.event_cycles) == (1, 1)
    assert loop.cycle.counters().frames_in == 2  # the wheels were taken on the way
    lead = loop.cycle.monitor.latest(RadarLead)
    assert lead is not None and lead.gap_m == 30.0
    assert _ids(peer)[0] == 0x200
    # the next regular deadline is one period after the sample's arrival, not the far one
    assert before + loop.period_ns <= nxt <= time.monotonic_ns() + loop.period_ns


def test_after_a_stall_one_cycle_runs_on_the_newest_of_the_waiting_samples(rig) -> None:  # type: ignore[no-untyped-def]
    loop, peer, enc = rig
    for gap_m in (30.0, 29.9, 29.8, 29.7):  # four samples came while the process stalled
        _send(peer, enc, RadarLead(True, gap_m, -2.0, 0.0))
    loop.run_once(_far())
    assert (loop.cycles, loop.event_cycles, loop.cycle.radar_samples) == (1, 1, 4)
    lead = loop.cycle.monitor.latest(RadarLead)
    assert lead is not None and lead.gap_m == pytest.approx(29.7, abs=0.01)


def test_frames_that_complete_no_sample_wait_for_the_deadline(rig) -> None:  # type: ignore[no-untyped-def]
    loop, peer, enc = rig
    _send(peer, enc, WheelSpeeds(*(20.0 / R,) * 4))
    bad = enc.encode(RadarLead(True, 30.0, -2.0, 0.0))
    corrupt = bytes(bad.data[:-1]) + bytes(((bad.data[-1] ^ 0xFF),))
    peer.send(can.Message(arbitration_id=bad.arbitration_id, data=corrupt, is_extended_id=False))
    deadline = time.monotonic_ns() + 20_000_000
    nxt = loop.run_once(deadline)
    assert (loop.cycles, loop.event_cycles) == (1, 0)  # a RADAR_LEAD with a bad CRC: none
    assert loop.cycle.counters().frames_in == 2
    # the regular grid goes on (a host that woke us late: a later deadline of it)
    assert nxt > deadline and (nxt - deadline) % loop.period_ns == 0


def test_a_sample_sooner_than_the_minimum_interval_waits(rig) -> None:  # type: ignore[no-untyped-def]
    loop, peer, enc = rig
    loop.min_event_interval_ns = int(2 * FAR_S * 1e9)  # the next event only after the deadline
    _send(peer, enc, RadarLead(True, 30.0, -2.0, 0.0))
    loop.run_once(_far())
    _send(peer, enc, RadarLead(True, 30.0, -2.0, 0.0))
    deadline = time.monotonic_ns() + 20_000_000
    loop.run_once(deadline)
    assert (loop.cycles, loop.event_cycles, loop.events_deferred) == (2, 1, 1)
    assert loop.cycle.radar_samples == 2  # taken, and used by the regular cycle


def test_the_status_instant_is_a_deadline_of_its_own(rig) -> None:  # type: ignore[no-untyped-def]
    loop, peer, enc = rig
    _send(peer, enc, RadarLead(True, 30.0, -2.0, 0.0))
    loop.run_once(_far())
    assert _ids(peer) == [0x200, STATUS_ID]  # the first cycle sends a status
    due = loop.status_due_ns
    assert due is not None
    loop.run_once(_far())  # no frame comes: the cycle is the status grid's, at ``due``
    assert (loop.cycles, loop.event_cycles) == (2, 1)
    assert _ids(peer) == [0x200, STATUS_ID]
    assert loop.status_due_ns == due + loop.status_period_ns  # on the grid


def test_status_grid_keeps_the_period_whatever_the_cycle_times(rig) -> None:  # type: ignore[no-untyped-def]
    loop, _peer, _enc = rig
    period = loop.status_period_ns
    t = 1_000_000_000
    sent = []
    # cycles 0.3-2 ms apart (event-timed), and one on every status instant (as _wait does)
    steps = [300_000, 1_700_000, 2_000_000, 900_000, 1_100_000, 450_000]
    for k in range(2000):
        due = loop.status_due_ns
        nxt = t + steps[k % len(steps)]
        t = nxt if due is None or nxt <= due else due
        if loop.status_now(t):
            sent.append(t)
    gaps = [b - a for a, b in itertools.pairwise(sent)]
    assert gaps and all(g == period for g in gaps)
    # a stall longer than a status period: the grid starts again from the late cycle
    late = sent[-1] + 3 * period + 123
    assert loop.status_now(late)
    assert loop.status_due_ns == late + period


def test_a_status_period_of_one_cycle_is_a_status_with_every_cycle() -> None:
    bus = can.Bus(interface="virtual", channel=f"aebd-every-{uuid.uuid4().hex}")
    try:
        config = parse_config({"runtime": {"status_period_cycles": 1}}, source="t")
        loop = RadarTriggeredLoop(ControlCycle(config, DB), bus, offset_us=0)
        assert all(loop.status_now(t) for t in (0, 300_000, 400_000, 2_400_000, 2_500_000))
    finally:
        bus.shutdown()


def test_the_configuration_picks_the_loop() -> None:
    bus = can.Bus(interface="virtual", channel=f"aebd-pick-{uuid.uuid4().hex}")
    try:
        radar = parse_config({"runtime": {"trigger": "radar"}}, source="t")
        assert type(monotonic_loop(ControlCycle(radar, DB), bus)) is RadarTriggeredLoop
        tick = parse_config({"runtime": {"trigger": "tick"}}, source="t")
        assert type(monotonic_loop(ControlCycle(tick, DB), bus)) is MonotonicLoop
    finally:
        bus.shutdown()
    with pytest.raises(ConfigError) as err:
        parse_config({"runtime": {"trigger": "scan"}}, source="t.toml")
    assert err.value.errors == ["t.toml: runtime.trigger = 'scan': must be 'tick' or 'radar'"]
    assert RuntimeConfig().trigger in ("tick", "radar")


def _car_stage(name: str):  # type: ignore[no-untyped-def]
    profile = load_profile(name)
    stages = vehicle_stages(AebdConfig(), DB, profile, transmitting=True, bus_clock=False)
    return profile, ProfileCodec(profile), stages[0]


def _values(profile) -> dict[str, float | bool]:  # type: ignore[no-untyped-def]
    wheel = 20.0 / profile.params.rolling_radius_m
    return {
        "ego_speed_mps": 20.0,
        **{f"wheel_speed_{w}_radps": wheel for w in ("fl", "fr", "rl", "rr")},
        "aeb_switch_on": True,
        "lead_valid": True,
        "lead_gap_m": 30.0,
        "lead_rel_speed_mps": -2.0,
    }


def test_a_track_radar_completes_its_sample_with_the_scans_last_slot() -> None:
    profile, car, stage = _car_stage("toyota_rav4_2017")
    tracks = profile.radar_tracks
    assert tracks is not None
    ids = {name: key for key, name in car.received_messages().items()}
    values = _values(profile)
    t = 10.0
    for scan in range(3):
        for i, name in enumerate(tracks.message_names()):
            role, fid = ids[name]
            track = TrackValues(i, 30.0 if i == 0 else 0.0, 0.0, -2.0, i == 0, False)
            data = car.encode_sensor(name, values, track=track).data
            before = stage.radar_samples
            stage.on_frame(CanFrame(fid, bytes(data)), t, role)
            t += 0.0002
            last = i == len(tracks.message_names()) - 1
            assert stage.radar_samples - before == (1 if last else 0), (scan, i)
        t += 0.05


def test_a_one_object_radar_completes_a_sample_with_each_scc11() -> None:
    profile, car, stage = _car_stage("hyundai_kona_ev_2019")
    values = _values(profile)
    counted = {}
    for (role, fid), name in sorted(car.received_messages().items()):
        data = car.encode_sensor(name, values).data
        before = stage.radar_samples
        stage.on_frame(CanFrame(fid, bytes(data)), 1.0, role)
        counted[name] = stage.radar_samples - before
    assert counted.pop("SCC11") == 1
    assert set(counted.values()) == {0}


def test_a_car_bus_waits_with_a_microsecond_timeout_not_epolls_milliseconds() -> None:
    """The loop blocks in MultiBus.recv with the time to its deadline as the timeout; epoll
    (the default selector) rounds that up to whole milliseconds: up to 1 ms late."""
    import selectors

    from aebd.runtime.bus import open_bus as _open
    from aebd.runtime.multibus import MultiBus
    from tools.udp_daemon import random_group

    g1, port = random_group()
    g2, _ = random_group()
    buses = {"a": _open("udp_multicast", g1, {"port": port}, None)}
    buses["b"] = _open("udp_multicast", g2, {"port": port}, None)
    multi = MultiBus(buses, "a")
    try:
        assert isinstance(multi._selector, selectors.SelectSelector)
        assert multi.recv(0.0005) is None  # nothing sent: the timeout runs out
    finally:
        multi.shutdown()


def test_a_reload_says_the_trigger_needs_a_restart() -> None:
    cycle = ControlCycle(parse_config({"runtime": {"trigger": "radar"}}, source="t"), DB)
    notes = cycle.reconfigure(parse_config({"runtime": {"trigger": "tick"}}, source="t"))
    assert notes == ["[runtime] trigger takes effect after a restart"]
    assert cycle.config.runtime.trigger == "radar"  # what runs, until the restart
    assert cycle.reconfigure(parse_config({"runtime": {"trigger": "radar"}}, source="t")) == []
