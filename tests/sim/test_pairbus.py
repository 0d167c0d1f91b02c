"""hil_sim.pairbus: the in-process two-endpoint bus behaves like a python-can bus."""

from __future__ import annotations

import time
from collections.abc import Iterator

import can
import pytest

from hil_sim.pairbus import PairBus

Pair = tuple[PairBus, PairBus]


@pytest.fixture()
def pair() -> Iterator[Pair]:
    ticks = iter(range(1000, 2000))
    a, b = PairBus.pair("t", clock=lambda: float(next(ticks)))
    yield a, b
    a.shutdown()
    b.shutdown()


def _msg(arbitration_id: int, data: bytes = b"\x01\x02") -> can.Message:
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False, is_rx=False)


def test_frames_go_both_ways_and_never_back_to_the_sender(pair: Pair) -> None:
    a, b = pair
    a.send(_msg(0x100, b"\xaa"))
    b.send(_msg(0x200, b"\xbb"))
    got_b = b.recv(0.0)
    got_a = a.recv(0.0)
    assert got_b is not None and got_b.arbitration_id == 0x100 and bytes(got_b.data) == b"\xaa"
    assert got_a is not None and got_a.arbitration_id == 0x200 and bytes(got_a.data) == b"\xbb"
    assert a.recv(0.0) is None and b.recv(0.0) is None  # no self-reception


def test_order_is_preserved(pair: Pair) -> None:
    a, b = pair
    for i in range(50):
        a.send(_msg(i, bytes([i])))
    assert b.pending == 50
    got = [b.recv(0.0) for _ in range(50)]
    assert [(m.arbitration_id, bytes(m.data)) for m in got if m is not None] == [
        (i, bytes([i])) for i in range(50)
    ]
    assert b.pending == 0


def test_received_frames_are_stamped_rx_channel_and_time(pair: Pair) -> None:
    a, b = pair
    a.send(_msg(0x7F0))
    a.send(_msg(0x7F0))
    first, second = b.recv(0.0), b.recv(0.0)
    assert first is not None and second is not None
    assert first.is_rx and first.channel == "t" and not first.is_extended_id
    assert (first.timestamp, second.timestamp) == (1000.0, 1001.0)  # clock() per send


def test_the_default_timestamp_is_wall_time() -> None:
    a, b = PairBus.pair()
    before = time.time()
    a.send(_msg(1))
    msg = b.recv(0.0)
    assert msg is not None and before <= msg.timestamp <= time.time()
    a.shutdown()
    b.shutdown()


def test_send_hands_the_message_itself_over(pair: Pair) -> None:
    """The documented aliasing rule: no copy, so the sender must not touch it again."""
    a, b = pair
    sent = _msg(0x123)
    a.send(sent)
    assert b.recv(0.0) is sent and sent.is_rx


def test_recv_on_an_empty_queue_returns_none_after_the_timeout(pair: Pair) -> None:
    _, b = pair
    assert b.recv(0.0) is None
    assert b.recv(timeout=0.0) is None
    t0, cpu0 = time.monotonic(), time.process_time()
    assert b.recv(0.05) is None
    assert time.monotonic() - t0 >= 0.045  # waited, as a real bus would
    assert time.process_time() - cpu0 < 0.02  # asleep, not spinning


def test_recv_forever_on_an_empty_queue_raises_instead_of_hanging(pair: Pair) -> None:
    _, b = pair
    with pytest.raises(can.CanOperationError, match="forever"):
        b.recv()


def test_filters_are_applied_in_software(pair: Pair) -> None:
    a, b = pair
    b.set_filters([{"can_id": 0x200, "can_mask": 0x7FF, "extended": False}])
    a.send(_msg(0x100))
    a.send(_msg(0x200))
    a.send(_msg(0x300))
    got = b.recv(0.0)
    assert got is not None and got.arbitration_id == 0x200
    assert b.recv(0.0) is None and b.pending == 0  # 0x300 was consumed and dropped
    b.set_filters(None)
    a.send(_msg(0x300))
    got = b.recv(0.0)
    assert got is not None and got.arbitration_id == 0x300


def test_filters_given_at_construction_apply() -> None:
    bus = PairBus("f", can_filters=[{"can_id": 0x10, "can_mask": 0x7FF}])
    assert bus.filters == [{"can_id": 0x10, "can_mask": 0x7FF}]
    bus.shutdown()


def test_send_and_recv_after_shutdown_raise(pair: Pair) -> None:
    a, b = pair
    a.shutdown()
    with pytest.raises(can.CanOperationError):
        a.send(_msg(1))
    with pytest.raises(can.CanOperationError):
        a.recv(0.0)
    a.shutdown()  # twice is fine
    b.send(_msg(2))  # the peer is gone: dropped, as on a bus nobody listens to
    assert a.pending == 0 and b.pending == 0


def test_shutdown_discards_what_was_queued(pair: Pair) -> None:
    a, b = pair
    a.send(_msg(1))
    b.shutdown()
    assert b.pending == 0


def test_context_manager_shuts_down() -> None:
    a, b = PairBus.pair("cm")
    with a as bus, b:
        assert isinstance(bus, can.BusABC)
        bus.send(_msg(1))
    with pytest.raises(can.CanOperationError):
        a.send(_msg(1))
    with pytest.raises(can.CanOperationError):
        b.recv(0.0)


def test_an_unpaired_endpoint_refuses_to_send() -> None:
    bus = PairBus("alone")
    with pytest.raises(can.CanOperationError, match="no peer"):
        bus.send(_msg(1))
    bus.shutdown()
