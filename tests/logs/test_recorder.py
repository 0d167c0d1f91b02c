"""Recorder: formats round trip, direction kept, never blocks, drops counted, disk errors."""

from __future__ import annotations

import errno
import logging
import threading
from pathlib import Path

import can
import pytest

from aebd.logs import LogError, Recorder, open_log, open_recorder

FRAMES = [
    (0x120, bytes(range(8)), 1700000000.123456, True),
    (0x7F0, bytes([1, 0, 0, 0, 0xD0, 0x07, 0, 0]), 1700000000.124, True),
    (0x200, bytes([0xC2, 1, 0, 0, 0, 0, 0, 0]), 1700000000.125, False),
    (0x210, bytes([0xCA, 0, 0x41, 0, 0, 0, 0, 0]), 1700000000.125, False),
    (0x130, b"\x01\x02", 1700000000.126, True),
]


def _record(path: Path, capacity: int = 1000) -> Recorder:
    rec = open_recorder(path, capacity=capacity)
    for fid, data, t_s, is_rx in FRAMES:
        (rec.rx if is_rx else rec.tx)(fid, data, t_s)
    rec.close()
    return rec


@pytest.mark.parametrize("suffix", [".log", ".log.gz", ".asc", ".blf"])
def test_round_trip_keeps_ids_data_direction_and_time(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"run{suffix}"
    rec = _record(path)
    assert rec.dropped == 0 and rec.error is None and rec.written == len(FRAMES)
    frames = list(open_log(path))
    assert [(f.arbitration_id, f.data, f.is_rx) for f in frames] == [
        (fid, data, is_rx) for fid, data, _, is_rx in FRAMES
    ]
    t0 = frames[0].t_s
    # .asc stores times relative to the first frame; the others absolute; all to the µs.
    for frame, (_, _, t_s, _) in zip(frames, FRAMES, strict=True):
        assert frame.t_s - t0 == pytest.approx(t_s - FRAMES[0][2], abs=2e-6)


def test_candump_text_is_candump_l_with_python_can_direction(tmp_path: Path) -> None:
    path = tmp_path / "run.log"
    _record(path)
    lines = path.read_text().splitlines()
    assert lines[0] == "(1700000000.123456) can0 120#0001020304050607 R"
    assert lines[2] == "(1700000000.125000) can0 200#C201000000000000 T"
    # and python-can's own reader agrees
    assert [m.arbitration_id for m in can.LogReader(path)] == [f[0] for f in FRAMES]


def test_bad_suffix_and_unwritable_place_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"cannot record to a \.txt file"):
        open_recorder(tmp_path / "run.txt")
    with pytest.raises(LogError, match="cannot open for writing") as info:
        open_recorder(tmp_path / "no" / "such" / "dir" / "run.log")
    assert "\n" not in str(info.value)


class _BlockingSink:
    """A writer that blocks until released: stands for a disk that stalls."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.entered = threading.Event()
        self.messages: list[can.Message] = []
        self.stopped = False

    def on_message_received(self, msg: can.Message) -> None:
        self.entered.set()
        self.release.wait(10.0)
        self.messages.append(msg)

    def stop(self) -> None:
        self.stopped = True


def test_full_queue_drops_and_counts_instead_of_blocking() -> None:
    sink = _BlockingSink()
    rec = Recorder(sink, capacity=10)
    rec.rx(0x120, b"\x00" * 8, 0.0)
    assert sink.entered.wait(10.0)  # the writer thread holds frame 0; the queue is empty
    for k in range(1, 26):  # 25 more: 10 fit, 15 are dropped, none of these calls blocks
        rec.tx(0x200, bytes([k]) * 8, k * 0.002)
    assert rec.dropped == 15
    sink.release.set()
    rec.close()
    assert sink.stopped
    assert len(sink.messages) == 11 and rec.written == 11
    assert [m.data[0] for m in sink.messages[1:]] == list(range(1, 11))
    assert all(not m.is_rx for m in sink.messages[1:])


class _FullDisk:
    def __init__(self, good: int) -> None:
        self.good = good
        self.calls = 0

    def on_message_received(self, msg: can.Message) -> None:
        self.calls += 1
        if self.calls > self.good:
            raise OSError(errno.ENOSPC, "No space left on device")

    def stop(self) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")


def test_disk_full_is_reported_once_and_recording_never_raises(
    caplog: pytest.LogCaptureFixture,
) -> None:
    sink = _FullDisk(good=3)
    with caplog.at_level(logging.ERROR, logger="aebd.logs"):
        rec = Recorder(sink, name="run.log", capacity=1000)
        for k in range(50):
            rec.rx(0x120, b"\x00" * 8, k * 0.002)  # never raises, whatever the disk does
        rec.close()
        rec.rx(0x120, b"\x00" * 8, 1.0)  # after close: counted, not raised
    assert rec.error == "recording to run.log stopped: No space left on device"
    assert rec.written == 3
    assert rec.written + rec.dropped == 51
    errors = [r for r in caplog.records if r.levelno == logging.ERROR]
    assert len(errors) == 1 and "No space left on device" in errors[0].getMessage()
    assert sink.calls == 4  # the writer stops trying after the first failure


def test_close_is_idempotent_and_context_manager_closes(tmp_path: Path) -> None:
    path = tmp_path / "run.log"
    with open_recorder(path) as rec:
        rec.rx(0x120, b"\x11" * 8, 0.5)
    rec.close()
    rec.tx(0x200, b"\x22" * 8, 0.6)  # after close: not written, counted
    assert rec.dropped == 1
    assert path.read_text() == "(0.500000) can0 120#1111111111111111 R\n"


@pytest.mark.parametrize(
    ("channel", "written"),
    [
        (None, "can0"),
        ("", "can0"),
        ("vcan0", "vcan0"),
        ("239.74.163.2", "239.74.163.2"),
        ("my bus", "my_bus"),
    ],
)
def test_channel_name_is_one_candump_field(
    tmp_path: Path, channel: str | None, written: str
) -> None:
    path = tmp_path / "run.log"
    with open_recorder(path, channel=channel) as rec:  # type: ignore[arg-type]
        rec.rx(0x120, b"\x11" * 8, 0.5)
    assert path.read_text() == f"(0.500000) {written} 120#1111111111111111 R\n"
    assert len(list(open_log(path))) == 1


def test_close_gives_up_on_a_stuck_disk_without_raising() -> None:
    sink = _BlockingSink()
    rec = Recorder(sink, name="stuck.log")
    rec.rx(0x120, b"\x00" * 8, 0.0)
    assert sink.entered.wait(10.0)
    rec.close(timeout_s=0.05)
    assert rec.error is not None and "did not finish" in rec.error
    assert not sink.stopped  # not closed under the writer's feet
    sink.release.set()


def test_real_enospc_from_dev_full(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here to stand for a full disk")
    full = tmp_path / "full.log"
    full.symlink_to("/dev/full")
    with caplog.at_level(logging.ERROR, logger="aebd.logs"):
        rec = open_recorder(full)
        for k in range(20000):  # well past python's write buffer
            rec.rx(0x120, b"\x00" * 8, k * 0.002)
        rec.close()
    assert rec.error is not None and "No space left on device" in rec.error
    assert len([r for r in caplog.records if r.levelno == logging.ERROR]) == 1


def test_a_mutable_buffer_is_copied_when_recorded() -> None:
    sink = _BlockingSink()
    rec = Recorder(sink)
    rec.rx(0x130, b"\x00" * 8, 0.0)
    assert sink.entered.wait(10.0)  # the writer is busy: the next frame waits in the queue
    buf = bytearray(b"\x11" * 8)
    rec.rx(0x120, buf, 0.5)  # type: ignore[arg-type]
    buf[:] = b"\x22" * 8  # the caller reuses its buffer at once
    sink.release.set()
    rec.close()
    assert bytes(sink.messages[1].data) == b"\x11" * 8
