"""Fault injection through the codec, checked with the codec's own decoder."""

from __future__ import annotations

from aebd.codec import DecodeStatus, EgoMotion, Encoder, decode, load_database
from hil_sim.sensors.faults import FaultInjector, FaultSpec

DB = load_database()
MSG = EgoMotion(20.0, -1.0, 2.0, 0.0)


def _frames(fault: FaultSpec, n: int = 10) -> list[bytes | None]:
    inj = FaultInjector(Encoder(DB), (fault,))
    out = []
    for k in range(n):
        f = inj.encode(MSG, k * 0.002)
        out.append(f.data if f is not None else None)
    return out


def test_crc_corruption_in_the_window_only() -> None:
    frames = _frames(FaultSpec("crc", "EGO_MOTION", 0.004, 0.010))
    status = [decode(DB, 0x140, d).status if d else None for d in frames]
    assert status[:2] == [DecodeStatus.OK] * 2
    assert status[2:5] == [DecodeStatus.BAD_CRC] * 3
    assert status[5:] == [DecodeStatus.OK] * 5


def test_silence() -> None:
    frames = _frames(FaultSpec("silence", "EGO_MOTION", 0.004, 0.010))
    assert [d is None for d in frames] == [False] * 2 + [True] * 3 + [False] * 5


def test_frozen_and_jumping_counters() -> None:
    frozen = [
        decode(DB, 0x140, d).counter
        for d in _frames(FaultSpec("frozen_counter", "EGO_MOTION", 0.004, 0.010))
        if d
    ]
    assert frozen[:5] == [0, 1, 2, 2, 2] and frozen[5] == 2
    jump = [
        decode(DB, 0x140, d).counter
        for d in _frames(FaultSpec("jump_counter", "EGO_MOTION", 0.004, 0.010))
        if d
    ]
    assert jump[:5] == [0, 1, 3, 5, 7]


def test_value_override_reaches_the_bus() -> None:
    frames = _frames(FaultSpec("value", "EGO_MOTION", 0.0, 0.004, "speed_mps", 90.0), 3)
    res = [decode(DB, 0x140, d) for d in frames if d]
    assert isinstance(res[0].message, EgoMotion) and res[0].message.speed_mps == 90.0
    assert isinstance(res[2].message, EgoMotion) and res[2].message.speed_mps == 20.0
