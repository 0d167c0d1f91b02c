"""RxMonitor: CRC/counter/DLC/range errors, five-strike invalidation, timeouts, impersonation."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aebd.codec import (
    AebBrakeCmd,
    AebStatus,
    CodecError,
    DecodeStatus,
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    RxMonitor,
    SimClock,
    WheelSpeeds,
    load_database,
)
from aebd.icd import FaultFlags

DB = load_database()
OK = DecodeStatus.OK

SENSORS: dict[type[Message], Message] = {
    RadarLead: RadarLead(True, 40.0, -3.0, 0.0),
    WheelSpeeds: WheelSpeeds(50.0, 50.0, 50.0, 50.0),
    EgoMotion: EgoMotion(17.0, 0.0, 0.0, 0.0),
    Powertrain: Powertrain(100.0, 10.0),
    DriverInput: DriverInput(False, True),
}
STALE_FLAG = {
    RadarLead: FaultFlags.RADAR_STALE,
    WheelSpeeds: FaultFlags.WHEEL_SPEEDS_STALE,
    EgoMotion: FaultFlags.EGO_MOTION_STALE,
    Powertrain: FaultFlags.POWERTRAIN_STALE,
    DriverInput: FaultFlags.DRIVER_INPUT_STALE,
}
ALL_STALE = 0b11111


def feed(mon: RxMonitor, enc: Encoder, msg: Message, now_s: float, **raw: object) -> DecodeStatus:
    frame = enc.encode_raw(msg, **raw) if raw else enc.encode(msg)  # type: ignore[arg-type]
    return mon.on_frame(frame.arbitration_id, frame.data, now_s).status


def fresh(**kwargs: object) -> tuple[RxMonitor, Encoder]:
    return RxMonitor(DB, **kwargs), Encoder(DB)  # type: ignore[arg-type]


def test_before_any_frame_nothing_is_stale_until_its_timeout_since_the_first_cycle() -> None:
    """ICD, Receiver: a message never received is "not yet received" until its timeout has
    passed since the first control cycle (the first fault_flags query, here at 5 s); then
    it is stale as any other."""
    mon, _ = fresh()
    assert mon.is_stale(RadarLead, 5.0)  # no cycle yet: nothing to age it from
    assert mon.fault_flags(5.0) == 0
    seen = 0
    for cls, bit in STALE_FLAG.items():
        timeout_s = mon.timeout_s(cls)
        assert not mon.fault_flags(5.0 + timeout_s - 0.0005) & bit
        assert mon.fault_flags(5.0 + timeout_s) & bit
        seen |= bit
    assert mon.fault_flags(5.2) == ALL_STALE == seen
    assert mon.latest(RadarLead) is None and mon.latest_time_s(RadarLead) is None


def test_good_frames_are_accepted_and_clear_the_flags() -> None:
    mon, enc = fresh()
    for cls, msg in SENSORS.items():
        assert feed(mon, enc, msg, 1.0) is OK
        assert mon.latest(cls) == msg and mon.latest_time_s(cls) == 1.0
    assert mon.fault_flags(1.0) == 0
    assert mon.stats().of(RadarLead).frames_ok == 1


def test_fault_bits_are_the_core_fault_flags() -> None:
    from aebd.codec import monitor

    assert monitor.MESSAGE_INVALID_BIT == FaultFlags.MESSAGE_INVALID
    assert monitor.IMPERSONATION_BIT == FaultFlags.IMPERSONATION
    assert sum(STALE_FLAG.values()) == ALL_STALE


def test_corrupted_crc_is_discarded_and_counted() -> None:
    mon, enc = fresh()
    msg = RadarLead(True, 10.0, 0.0, 0.0)
    assert feed(mon, enc, SENSORS[RadarLead], 0.0) is OK
    assert feed(mon, enc, msg, 0.002, corrupt_crc=True) is DecodeStatus.BAD_CRC
    assert mon.latest(RadarLead) == SENSORS[RadarLead]
    s = mon.stats().of(RadarLead)
    assert (s.crc_errors, s.error_count, s.valid) == (1, 1, True)
    # the lost frame's counter is missing: the next frame is a counter jump of 2
    assert feed(mon, enc, msg, 0.004) is DecodeStatus.COUNTER_ERROR
    assert feed(mon, enc, msg, 0.006) is OK
    s = mon.stats().of(RadarLead)
    assert (s.counter_errors, s.error_count) == (1, 1)


def test_frozen_counter_is_an_error_every_frame_until_invalid() -> None:
    mon, enc = fresh()
    msg = EgoMotion(5.0, 0.0, 0.0, 0.0)
    assert feed(mon, enc, msg, 0.0, counter=3) is OK
    statuses = [feed(mon, enc, msg, 0.002 * i, counter=3) for i in range(1, 7)]
    assert statuses == [DecodeStatus.COUNTER_ERROR] * 6
    s = mon.stats().of(EgoMotion)
    assert (s.counter_errors, s.error_count, s.valid) == (6, 6, False)
    assert mon.fault_flags(0.012) & FaultFlags.MESSAGE_INVALID


def test_jumping_counter_costs_one_error_then_the_new_sequence_is_accepted() -> None:
    mon, enc = fresh()
    msg = WheelSpeeds(1.0, 1.0, 1.0, 1.0)
    assert feed(mon, enc, msg, 0.0) is OK  # counter 0
    assert feed(mon, enc, msg, 0.002, counter=9) is DecodeStatus.COUNTER_ERROR
    assert feed(mon, enc, msg, 0.004) is OK  # 10 follows 9
    assert mon.stats().of(WheelSpeeds).error_count == 0


def test_counter_wrap_14_to_0_is_a_good_increment() -> None:
    mon, enc = fresh()
    msg = DriverInput(True, True)
    statuses = [feed(mon, enc, msg, 0.02 * i) for i in range(40)]
    assert statuses == [OK] * 40
    assert mon.stats().of(DriverInput).counter_errors == 0


def test_counter_15_is_an_error_and_keeps_the_reference() -> None:
    mon, enc = fresh()
    msg = Powertrain(0.0, 0.0)
    assert feed(mon, enc, msg, 0.0) is OK  # 0
    assert feed(mon, enc, msg, 0.01, counter=15, advance=False) is DecodeStatus.BAD_COUNTER_VALUE
    assert feed(mon, enc, msg, 0.02, counter=2) is DecodeStatus.COUNTER_ERROR  # 1 was lost
    s = mon.stats().of(Powertrain)
    assert (s.counter_errors, s.bad_counter_values, s.error_count) == (2, 1, 2)


def test_first_frame_sets_the_reference_whatever_its_counter() -> None:
    mon, enc = fresh()
    assert feed(mon, enc, SENSORS[RadarLead], 0.0, counter=11) is OK
    assert feed(mon, enc, SENSORS[RadarLead], 0.002) is OK  # 12


def test_five_strikes_invalid_and_recovery_at_zero() -> None:
    mon, enc = fresh()
    good = RadarLead(True, 30.0, -1.0, 0.0)
    assert feed(mon, enc, good, 0.0) is OK
    t = 0.0
    for i in range(5):
        t += 0.002
        assert mon.is_valid(RadarLead), i  # valid up to the fifth error
        feed(mon, enc, good, t, corrupt_crc=True, advance=False)
    assert not mon.is_valid(RadarLead)
    assert mon.fault_flags(t) & FaultFlags.MESSAGE_INVALID
    # five good frames count down; values of the first four are not used
    newer = RadarLead(True, 20.0, -2.0, 0.0)
    for i in range(4):
        t += 0.002
        assert feed(mon, enc, newer, t) is DecodeStatus.MESSAGE_INVALID
        assert mon.stats().of(RadarLead).error_count == 4 - i
        assert mon.latest(RadarLead) == good
    t += 0.002
    assert feed(mon, enc, newer, t) is OK  # back to zero: valid, values used
    assert mon.is_valid(RadarLead) and mon.latest(RadarLead) == newer
    assert mon.latest_time_s(RadarLead) == pytest.approx(t)
    assert not mon.fault_flags(t) & FaultFlags.MESSAGE_INVALID
    s = mon.stats().of(RadarLead)
    assert (s.crc_errors, s.rejected_while_invalid, s.error_count) == (5, 4, 0)


def test_four_errors_keep_the_message_valid_and_good_frames_count_down() -> None:
    mon, enc = fresh()
    msg = DriverInput(False, False)
    feed(mon, enc, msg, 0.0)
    for _ in range(4):
        feed(mon, enc, msg, 0.0, corrupt_crc=True, advance=False)
    assert mon.is_valid(DriverInput)
    assert feed(mon, enc, msg, 0.02) is OK  # values used while valid with errors pending
    assert mon.stats().of(DriverInput).error_count == 3
    for _ in range(10):
        feed(mon, enc, msg, 0.02)
    assert mon.stats().of(DriverInput).error_count == 0  # never below zero


def test_wrong_dlc_counts_like_a_crc_error_and_out_of_range_adds_no_error() -> None:
    mon, enc = fresh()
    assert feed(mon, enc, SENSORS[EgoMotion], 0.0) is OK
    frame = enc.encode(SENSORS[EgoMotion])
    assert mon.on_frame(frame.arbitration_id, frame.data[:6], 0.002).status is DecodeStatus.BAD_DLC
    assert mon.on_frame(0x140, None, 0.002).status is DecodeStatus.BAD_DLC  # type: ignore[arg-type]
    bad = EgoMotion(150.0, 0.0, 0.0, 0.0)  # ICD max 100 m/s: implausible (bit 6), no error
    assert feed(mon, enc, bad, 0.004, counter=1) is DecodeStatus.OUT_OF_RANGE
    assert feed(mon, enc, SENSORS[EgoMotion], 0.006, counter=2) is OK  # reference moved
    s = mon.stats().of(EgoMotion)
    assert (s.dlc_errors, s.range_errors, s.error_count) == (2, 1, 1)
    assert mon.latest(EgoMotion) == SENSORS[EgoMotion]


@pytest.mark.parametrize(
    ("cls", "timeout_s"),
    [
        (RadarLead, 0.020),
        (WheelSpeeds, 0.020),
        (EgoMotion, 0.020),
        (Powertrain, 0.100),
        (DriverInput, 0.100),
    ],
)
def test_timeouts_per_message(cls: type[Message], timeout_s: float) -> None:
    mon, enc = fresh()
    assert mon.timeout_s(cls) == pytest.approx(timeout_s)
    for msg in SENSORS.values():
        feed(mon, enc, msg, 0.0)
    # keep every other message alive, let cls age
    for k in range(1, 60):
        t = 0.002 * k
        for other, msg in SENSORS.items():
            if other is not cls:
                feed(mon, enc, msg, t)
        if t < timeout_s - 1e-6:
            assert mon.fault_flags(t) == 0, t
    assert mon.fault_flags(timeout_s - 0.0005) == 0
    assert mon.fault_flags(timeout_s) == STALE_FLAG[cls]  # 10 periods (capped) without a frame
    assert mon.fault_flags(timeout_s + 0.0005) == STALE_FLAG[cls]
    assert feed(mon, enc, SENSORS[cls], timeout_s + 0.001) is OK
    assert mon.fault_flags(timeout_s + 0.001) == 0


@pytest.mark.parametrize(
    ("radar_period_s", "timeout_s"),
    [(0.002, 0.020), (0.005, 0.050), (0.010, 0.100), (0.020, 0.100), (0.050, 0.100)],
)
def test_radar_period_is_configurable_and_capped_at_100_ms(
    radar_period_s: float, timeout_s: float
) -> None:
    mon, enc = fresh(radar_period_s=radar_period_s)
    assert mon.timeout_s(RadarLead) == pytest.approx(timeout_s)
    assert mon.timeout_s(WheelSpeeds) == pytest.approx(0.020)  # others unchanged
    feed(mon, enc, SENSORS[RadarLead], 5.0)
    assert not mon.is_stale(RadarLead, 5.0 + timeout_s * 0.99)
    assert mon.is_stale(RadarLead, 5.0 + timeout_s)


def test_stale_at_exactly_ten_lockstep_periods() -> None:
    mon, enc = fresh()
    k0 = 246  # times as a lockstep run computes them: k * period
    feed(mon, enc, SENSORS[RadarLead], k0 * 0.002)
    assert not mon.is_stale(RadarLead, (k0 + 9) * 0.002)
    assert mon.is_stale(RadarLead, (k0 + 10) * 0.002)


def test_invalid_message_goes_stale_too() -> None:
    mon, enc = fresh()
    feed(mon, enc, SENSORS[WheelSpeeds], 0.0)
    for i in range(1, 30):  # frozen counter: frames keep coming, none is valid
        feed(mon, enc, SENSORS[WheelSpeeds], 0.002 * i, counter=0)
    assert mon.fault_flags(0.058) & FaultFlags.WHEEL_SPEEDS_STALE
    assert mon.fault_flags(0.058) & FaultFlags.MESSAGE_INVALID


@pytest.mark.parametrize("frame_id", [0x200, 0x210])
def test_impersonation_is_flagged_for_the_hold_time(frame_id: int) -> None:
    mon, enc = fresh(impersonation_hold_s=0.5)
    frame = enc.encode(
        AebBrakeCmd(5.0, True, 3) if frame_id == 0x200 else AebStatus(0, 25.5, False, 0, 0)
    )
    assert frame.arbitration_id == frame_id
    res = mon.on_frame(frame_id, frame.data, 10.0)
    assert res.status is DecodeStatus.IMPERSONATION and res.message is None
    assert mon.fault_flags(10.0) & FaultFlags.IMPERSONATION
    assert mon.fault_flags(10.49) & FaultFlags.IMPERSONATION
    mon.on_frame(frame_id, b"junk", 10.4)  # any frame with our id, even a bad one
    assert mon.fault_flags(10.89) & FaultFlags.IMPERSONATION
    assert not mon.fault_flags(10.91) & FaultFlags.IMPERSONATION
    assert mon.stats().impersonation_frames == 2


def test_simulator_side_monitors_the_daemon_messages() -> None:
    mon, enc = fresh(own_tx_ids=frozenset())
    cmd = AebBrakeCmd(2.5, True, 1)
    assert feed(mon, enc, cmd, 0.0) is OK
    assert mon.latest(AebBrakeCmd) == cmd
    assert mon.timeout_s(AebStatus) == pytest.approx(0.1)
    assert not mon.fault_flags(0.0) & FaultFlags.IMPERSONATION
    with pytest.raises(KeyError):
        RxMonitor(DB).latest(AebBrakeCmd)


def test_sim_clock_is_decoded_not_monitored() -> None:
    mon, enc = fresh()
    res = mon.on_frame(0x7F0, enc.encode(SimClock(7, 2000)).data, 0.0)
    assert res.status is OK and res.message == SimClock(7, 2000)
    assert mon.fault_flags(0.0) == 0  # start-up: not yet received
    assert mon.fault_flags(0.1) == ALL_STALE  # SIM_CLOCK refreshes no sensor message
    assert mon.on_frame(0x7F0, bytes(3), 0.0).status is DecodeStatus.BAD_DLC


def test_unknown_frames_are_counted_and_ignored() -> None:
    mon, _ = fresh()
    assert mon.on_frame(0x123, bytes(8), 0.0).status is DecodeStatus.UNKNOWN_ID
    assert mon.on_frame("x", bytes(8), 0.0).status is DecodeStatus.UNKNOWN_ID  # type: ignore[arg-type]
    assert mon.on_frame([1], bytes(8), 0.0).status is DecodeStatus.UNKNOWN_ID  # type: ignore[arg-type]
    assert mon.stats().unknown_frames == 3


def test_int_like_ids_are_monitored() -> None:
    class Id(int):
        pass

    mon, enc = fresh()
    frame = enc.encode(SENSORS[RadarLead])
    assert mon.on_frame(Id(0x120), frame.data, 0.0).status is OK
    assert mon.latest(RadarLead) == SENSORS[RadarLead]


def test_reset_forgets_everything() -> None:
    mon, enc = fresh()
    for msg in SENSORS.values():
        feed(mon, enc, msg, 0.0)
    mon.on_frame(0x200, bytes(8), 0.0)
    for _ in range(6):
        feed(mon, enc, SENSORS[RadarLead], 0.0, corrupt_crc=True)
    mon.reset()
    assert mon.fault_flags(1.0) == 0  # a new run: a new start-up window from this cycle
    assert mon.fault_flags(1.1) == ALL_STALE
    assert mon.latest(RadarLead) is None and mon.is_valid(RadarLead)
    assert mon.stats().of(RadarLead).crc_errors == 0
    assert feed(mon, enc, SENSORS[RadarLead], 0.0) is OK  # new reference, whatever counter


@pytest.mark.parametrize("bad", [0.0, -0.002, float("nan"), float("inf")])
def test_bad_periods_are_refused(bad: float) -> None:
    with pytest.raises(CodecError, match="radar_period_s"):
        RxMonitor(DB, radar_period_s=bad)


def test_a_period_of_the_wrong_type_is_refused() -> None:
    # CodecError from the check, or TypeError from a compiled module's own argument check
    with pytest.raises((CodecError, TypeError), match=r"radar_period_s|float"):
        RxMonitor(DB, radar_period_s="fast")  # type: ignore[arg-type]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([0x120, 0x130, 0x140, 0x150, 0x160, 0x200, 0x7F0, 0x7FF]),
            st.binary(max_size=9),
        ),
        max_size=40,
    )
)
def test_random_frames_never_raise_and_counts_stay_consistent(
    frames: list[tuple[int, bytes]],
) -> None:
    mon = RxMonitor(DB)
    for i, (frame_id, data) in enumerate(frames):
        res = mon.on_frame(frame_id, data, 0.001 * i)
        assert (res.message is not None) == (res.status is OK)
    flags = mon.fault_flags(0.001 * len(frames))
    assert 0 <= flags <= 0xFF and not flags & FaultFlags.IMPLAUSIBLE
    for s in mon.stats().messages:
        assert s.error_count >= 0
        if s.error_count == 0:
            assert s.valid
        if s.error_count >= 5:
            assert not s.valid


def test_non_finite_now_fails_safe() -> None:
    mon, enc = fresh()
    for msg in SENSORS.values():
        feed(mon, enc, msg, 1.0)
    mon.on_frame(0x210, bytes(8), 1.0)
    nan = float("nan")
    assert mon.fault_flags(nan) & 0xFF == ALL_STALE | FaultFlags.IMPERSONATION
    assert mon.fault_flags(1.0) == FaultFlags.IMPERSONATION
