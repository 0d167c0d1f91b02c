"""ProfileReceiver: the ICD's receiver rules per message of a car's profile."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from aebd.codec import Encoder, RxMonitor, load_database
from aebd.codec.e2e import Verdict
from aebd.codec.messages import AebBrakeCmd, RadarLead, WheelSpeeds
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec, TrackValues
from aebd.vehicles.receiver import STALE_BIT_OF_INPUT, ProfileReceiver
from tests.vehicles.vehicle_logs import KONA_LOG, frames

KONA = ProfileCodec(load_profile("hyundai_kona_ev_2019"))
ICD = ProfileCodec(load_profile("icd"))
WHL = bytes.fromhex("0080008000400080")  # a real WHL_SPD11 frame, counter 2


def _whl(counter: int) -> bytes:
    return KONA.protection_of("powertrain", 0x386).fill(0x386, WHL, counter)  # type: ignore[union-attr]


def test_kona_log_per_channel_no_invalid_message_and_the_missing_radar_flagged() -> None:
    receivers = {ch: ProfileReceiver(KONA) for ch in ("pcan", "ccan")}
    last = 0.0
    for t, channel, frame_id, data in frames(KONA_LOG):
        if last == 0.0:  # the first cycle: the start-up window begins
            for rx in receivers.values():
                assert rx.fault_flags(t) == 0  # nothing received yet, nothing stale yet
        receivers[channel].on_frame("powertrain", frame_id, data, t)
        last = t
        if 1958.0 < t < 1962.0:  # car on: everything but the radar arrives
            flags = receivers["pcan"].fault_flags(t)
            assert flags & 0b1 and not flags & 0b10, f"{flags:#x} at {t}"
    for rx in receivers.values():
        for name in ("WHL_SPD11", "TCS13", "ESP12"):
            counts = rx.counts(name)
            assert rx.is_valid(name) and counts["checksum_errors"] == 0, (name, counts)
            assert counts["frames_ok"] > 300, (name, counts)
    assert receivers["ccan"].inputs()["accel_pedal_pct"] == 0.0
    assert receivers["pcan"].is_stale("SCC11", last)


def test_bad_checksums_five_strikes_then_ten_good_frames() -> None:
    rx = ProfileReceiver(KONA)
    assert rx.on_frame("powertrain", 0x386, _whl(0), 0.0).accepted
    bad = bytearray(_whl(1))
    bad[0] ^= 1
    verdicts = [rx.on_frame("powertrain", 0x386, bytes(bad), 0.001 * k).verdict for k in range(12)]
    assert verdicts == [Verdict.BAD_CHECKSUM] * 12
    assert not rx.is_valid("WHL_SPD11") and rx.fault_flags(0.01) & (1 << 5)
    results = [rx.on_frame("powertrain", 0x386, _whl(k), 0.02).verdict for k in range(1, 11)]
    assert results == [Verdict.MESSAGE_INVALID] * 9 + [Verdict.OK]  # capped at ten
    assert rx.is_valid("WHL_SPD11") and not rx.fault_flags(0.02) & (1 << 5)


def test_frozen_counter_and_wrong_length() -> None:
    rx = ProfileReceiver(KONA)
    rx.on_frame("powertrain", 0x386, _whl(3), 0.0)
    assert rx.on_frame("powertrain", 0x386, _whl(3), 0.02).verdict is Verdict.COUNTER_ERROR
    assert rx.on_frame("powertrain", 0x386, _whl(4), 0.04).accepted
    assert rx.on_frame("powertrain", 0x386, _whl(5)[:7], 0.06).verdict is Verdict.BAD_CHECKSUM
    assert rx.counts("WHL_SPD11") == {
        "frames_ok": 2,
        "checksum_errors": 0,
        "counter_errors": 1,
        "dlc_errors": 1,
        "error_count": 1,
    }


def test_timeouts_per_message() -> None:
    rx = ProfileReceiver(KONA)
    assert rx.timeout_s("WHL_SPD11") == 0.1  # 10 x 20 ms, capped at 100 ms
    assert abs(rx.timeout_s("ESP12") - 0.1) < 1e-12
    assert rx.fault_flags(0.0) == 0  # the first cycle: nothing received yet, not stale yet
    assert not rx.is_stale("WHL_SPD11", 0.0999) and rx.is_stale("WHL_SPD11", 0.1)
    assert rx.fault_flags(0.1) & 0b11111 == 0b11111  # its timeout since the first cycle
    rx.on_frame("powertrain", 0x386, _whl(0), 1.0)
    assert not rx.is_stale("WHL_SPD11", 1.0999)
    assert rx.is_stale("WHL_SPD11", 1.1)
    assert rx.is_stale("WHL_SPD11", float("nan"))
    assert not rx.fault_flags(1.05) & 0b10


def test_impersonation_only_when_transmitting() -> None:
    scc12 = ProfileCodec(KONA.profile, KONA.dbcs).encode_command(AebBrakeCmd(0.0, False, 0))[0]
    shadow = ProfileReceiver(KONA)
    shadow.on_frame("powertrain", scc12.frame_id, scc12.data, 0.0)
    assert not shadow.fault_flags(0.0) & (1 << 7)
    active = ProfileReceiver(KONA, transmitting=True)
    active.on_frame("powertrain", scc12.frame_id, scc12.data, 0.0)
    assert active.fault_flags(0.5) & (1 << 7) and not active.fault_flags(1.0) & (1 << 7)


def test_rav4_tracks_are_reported_while_fresh() -> None:
    codec = ProfileCodec(load_profile("toyota_rav4_2017"))
    rx = ProfileReceiver(codec)
    frame = bytes.fromhex("93382608ac0901c9")  # TRACK_A_0 from the RAV4 log
    assert rx.on_frame("radar", 0x210, frame, 0.0).accepted
    (track,) = rx.tracks(0.05)
    assert track.index == 0 and track.valid and 71 < track.gap_m < 72
    assert rx.tracks(0.2) == []
    # the tracks are one group: one slot's frame keeps the radar fresh for the timeout
    assert not rx.fault_flags(0.05) & 1 and not rx.tracks_stale(0.0999)
    assert rx.fault_flags(0.1) & 1 and rx.tracks_stale(0.1)


RAV4 = ProfileCodec(load_profile("toyota_rav4_2017"))
SLOTS = [f"TRACK_A_{i}" for i in range(16)]


class _Radar:
    """The RAV4's 16 TRACK_A slots as a car sends them: a scan every 50 ms, each slot with
    its own counter; ``lose`` / ``corrupt``: slots whose frame of that scan is lost / has a
    bad checksum."""

    def __init__(self) -> None:
        self.car = ProfileCodec(RAV4.profile, RAV4.dbcs)
        self.rx = ProfileReceiver(RAV4)
        self.t = 0.0

    def scan(self, lose: set[int] = frozenset(), corrupt: set[int] = frozenset()) -> int:  # type: ignore[assignment]
        """One scan; the fault flags just after it."""
        for i, name in enumerate(SLOTS):
            track = TrackValues(i, 30.0 + i, 0.0, -1.0, True, False)
            frame = self.car.encode_sensor(name, {}, track)
            if i in lose:
                continue
            data = frame.data
            if i in corrupt:
                data = data[:-1] + bytes((data[-1] ^ 0x5A,))
            self.rx.on_frame("radar", frame.frame_id, data, self.t + 0.0005 * i)
        flags = self.rx.fault_flags(self.t + 0.01)
        self.t += 0.05
        return flags


def test_one_lost_track_frame_is_not_a_stale_radar() -> None:
    radar = _Radar()
    assert radar.scan() & 0b100001 == 0  # (no other message is sent: bits 1-4 are set)
    flags = [radar.scan(lose={4} if k == 3 else set()) & 0b100001 for k in range(40)]
    # the next frame of slot 4 has a counter jump: one counter error, its values unused
    assert radar.rx.counts("TRACK_A_4")["counter_errors"] == 1
    assert radar.rx.counts("TRACK_A_4")["error_count"] == 0  # good frames took it off
    # fault_flags between the frames, every 2 ms over a scan with a loss, too
    radar.scan(lose={4})
    t0 = radar.t
    between = [radar.rx.fault_flags(t0 + 0.002 * k) & 0b100001 for k in range(25)]
    assert not any(flags) and not any(between)


def test_every_track_slot_lost_in_turn_is_never_a_fault() -> None:
    radar = _Radar()
    flags = [radar.scan(lose={k % 16}) for k in range(64)]  # one slot lost in every scan
    assert not any(f & 0b100001 for f in flags), flags


def test_the_silent_track_group_is_stale_at_the_timeout() -> None:
    radar = _Radar()
    for _ in range(3):
        radar.scan()
    last_frame_s = radar.t - 0.05 + 0.0005 * 15
    assert radar.rx.timeout_s("TRACK_A_0") == 0.1  # 10 x 50 ms, capped at 100 ms
    assert not radar.rx.fault_flags(last_frame_s + 0.0999) & 1
    assert radar.rx.fault_flags(last_frame_s + 0.1) & 1
    radar.t += 0.2
    assert radar.scan() & 1 == 0  # fresh again with the next scan


@pytest.mark.parametrize(
    ("burst", "invalid_from", "valid_at"),
    [(3, None, 0), (4, 4, 5), (5, 4, 6), (12, 4, 10)],
)
def test_a_track_slot_checksum_burst_follows_the_icd_rules(
    burst: int, invalid_from: int | None, valid_at: int
) -> None:
    """Per slot, as per message on the ICD bus: each bad checksum is one error, and so is the
    first good frame after the burst (its counter has moved on by the burst's frames);
    invalid (bit 5) at the fifth error, valid again when the count is back at zero (capped
    at ten: at most ten good frames after that counter error). ``invalid_from``: the first
    of the burst + good frames with bit 5; ``valid_at``: the good frame from which it is
    clear. The other slots keep the radar fresh throughout (no bit 0)."""
    radar = _Radar()
    radar.scan()
    flags = [radar.scan(corrupt={7}) for _ in range(burst)]
    flags += [radar.scan() for _ in range(12)]
    invalid = [k for k, f in enumerate(flags) if f & 0b100000]
    if invalid_from is None:
        assert invalid == []
    else:
        assert invalid == list(range(invalid_from, burst + valid_at)), flags
    assert not any(f & 1 for f in flags)
    c = radar.rx.counts("TRACK_A_7")
    assert (c["checksum_errors"], c["counter_errors"], c["error_count"]) == (burst, 1, 0)


TIMES = st.lists(
    st.tuples(
        st.sampled_from(["TRACK_A_0", "TRACK_A_9", "SPEED", "KINEMATICS", "WHEEL_SPEEDS"]),
        st.floats(-0.05, 0.2),  # time step: back, equal or forward
        st.booleans(),  # the frame is corrupted (a checksum error where there is one)
    ),
    max_size=60,
)


@given(TIMES)
def test_incremental_fault_flags_are_those_of_a_full_walk(events: list[Any]) -> None:
    """The cheap per-cycle check gives what checking every message would, at any time."""
    rx = ProfileReceiver(RAV4)
    rx.fault_flags(0.0)  # the first cycle (the start-up window: is_stale agrees from here)
    car = ProfileCodec(RAV4.profile, RAV4.dbcs)
    profile = RAV4.profile
    bits: dict[str, int] = {}
    for inp, spec in profile.inputs.items():
        if spec.message is not None:
            bits[spec.message] = bits.get(spec.message, 0) | STALE_BIT_OF_INPUT.get(inp, 0)
    names = [n for n in set(RAV4.received_messages().values()) if n not in SLOTS]
    t = 0.0
    for name, dt, bad in events:
        t += dt
        track = TrackValues(0, 30.0, 0.0, -1.0, True, False) if name in SLOTS else None
        frame = car.encode_sensor(name, {"ego_speed_mps": 20.0}, track)
        data = frame.data if not bad else bytes((frame.data[0] ^ 1,)) + frame.data[1:]
        rx.on_frame(frame.role, frame.frame_id, data, t)
        for probe in (t, t + 0.05, t + 0.0999, t + 0.1, t + 0.3):
            want = 0
            for n in names:
                if bits.get(n) and rx.is_stale(n, probe):
                    want |= bits[n]
            if rx.tracks_stale(probe):
                want |= 1
            if not all(rx.is_valid(n) for n in set(RAV4.received_messages().values())):
                want |= 1 << 5
            assert rx.fault_flags(probe) == want, (name, t, probe)


# At most nine errors: aebd.codec.RxMonitor does not cap its error count at ten (the ICD
# says "never above ten"), so after longer bursts it needs more good frames than the ICD.
EVENTS = st.lists(
    st.sampled_from(["good", "bad_crc", "skip", "repeat", "short"]), max_size=40
).filter(lambda events: sum(e != "good" for e in events) <= 9)


@given(EVENTS)
def test_icd_profile_receiver_agrees_with_rxmonitor(events: list[str]) -> None:
    db = load_database()
    enc = Encoder(db)
    mon = RxMonitor(db)
    rx = ProfileReceiver(ICD)
    lead = RadarLead(True, 42.0, -3.0, 0.0)
    t = 0.0
    for event in events:
        t += 0.002
        if event == "bad_crc":
            frame = enc.encode_raw(lead, corrupt_crc=True).data
        elif event == "skip":
            enc.encode(lead)
            frame = enc.encode(lead).data
        elif event == "repeat":
            frame = enc.encode_raw(
                lead, counter=max(enc.next_counter(RadarLead) - 1, 0), advance=False
            ).data
        elif event == "short":
            frame = enc.encode(lead).data[:7]
        else:
            frame = enc.encode(lead).data
        want = mon.on_frame(0x120, frame, t).status.value == "ok"
        got = rx.on_frame("bus", 0x120, frame, t)
        assert got.accepted == want, (events, event)
        assert rx.is_valid("RADAR_LEAD") == mon.is_valid(RadarLead)
        assert (rx.fault_flags(t) & 0b100001) == (mon.fault_flags(t) & 0b100001)
    wheels = enc.encode(WheelSpeeds(1.0, 2.0, 3.0, 4.0))
    assert rx.on_frame("bus", 0x130, wheels.data, t).accepted
    assert rx.inputs()["wheel_speed_rr_radps"] == 4.0
