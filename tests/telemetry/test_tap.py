"""The cycle's side of telemetry: decimation, state changes kept, drop-oldest counting, and
the one line a missing `view` extra gives."""

from __future__ import annotations

import importlib.util
import math
import socket
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from aebd.core.types import Outputs
from aebd.icd import AebMode, AebState
from aebd.telemetry import missing_view
from aebd.telemetry.live import Telemetry
from aebd.telemetry.publisher import Publisher
from aebd.telemetry.schemas import CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC
from aebd.telemetry.sinks import TelemetryError, parse_endpoint
from aebd.telemetry.tap import TelemetryTap
from tests.runtime.test_cycle import inputs as make_inputs


def _out(state: AebState, ttc_s: float = math.inf) -> Outputs:
    return Outputs(0.0, False, AebMode.NONE, state, ttc_s, False, "test")


@dataclass
class FakeCycle:
    last_outputs: Outputs | None = None
    core_inputs: object = field(default_factory=make_inputs)
    fault_flags: int = 0
    inputs: object = None

    def counters(self) -> object:
        return None


def _run(tap: TelemetryTap, states: list[AebState], period_s: float = 0.002) -> None:
    cycle = FakeCycle()
    for k, state in enumerate(states):
        cycle.last_outputs = _out(state)
        tap(k * period_s, cycle)  # type: ignore[arg-type]


def test_the_cycle_record_is_decimated_to_50_hz_and_keeps_every_state_change() -> None:
    tap = TelemetryTap(None)
    # 1 s at 500 Hz: STANDBY, a FULL burst of 3 cycles in the middle of a 20 ms bin
    states = [AebState.STANDBY] * 500
    states[255:258] = [AebState.FULL] * 3
    _run(tap, states)
    recs = tap.take()
    cycles = [r for r in recs if r[0] == "cycle"]
    events = [r for r in recs if r[0] == "event"]
    assert len(events) == 3  # START -> STANDBY, -> FULL, -> STANDBY
    assert len(cycles) == 50 + 2
    assert {round(r[1], 6) for r in cycles} >= {0.51, 0.516}
    assert len(tap) == 0


class ListSink:
    def __init__(self) -> None:
        self.got: list[tuple[str, int, bytes]] = []

    def wants(self, topic: str) -> bool:
        return True

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        self.got.append((topic, log_time_ns, data))

    def close(self) -> None:
        pass


def test_a_full_queue_drops_the_oldest_and_counts_it() -> None:
    tap = TelemetryTap(16, frames=True)
    for i in range(40):
        tap.rx(0x120, bytes([i]), i * 0.001)
    assert tap.dropped == 24
    recs = tap.take()
    assert [r[3][0] for r in recs] == list(range(24, 40))  # the newest 16 kept
    tap.tx(0x100, b"\x00", 1.0)
    assert tap.dropped == 24 and len(tap) == 1


def test_the_publisher_writes_json_with_the_cycle_times() -> None:
    tap = TelemetryTap(None)
    _run(tap, [AebState.STANDBY] * 30)
    sink = ListSink()
    assert Publisher(tap, [sink]).pump() == len(sink.got) > 0
    topics = [t for t, _, _ in sink.got]
    assert topics.count(CYCLE_TOPIC) == 3  # 0 to 58 ms: the bins of 0, 20 and 40 ms
    assert topics.count(EVENTS_TOPIC) == 1 and topics.count(RATES_TOPIC) == 1
    assert sink.got[0][1] == 0


def test_live_frames_are_not_kept_without_a_recording() -> None:
    tap = TelemetryTap(16, frames=False)
    tap.rx(0x120, b"\x01", 0.0)
    assert len(tap) == 0


def test_endpoints() -> None:
    assert parse_endpoint("8765") == ("127.0.0.1", 8765)
    assert parse_endpoint("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_endpoint(":9000") == ("127.0.0.1", 9000)
    for bad in ("x", "host:", "70000", "a:-1"):
        with pytest.raises(TelemetryError, match="expected"):
            parse_endpoint(bad)


def test_without_the_view_extra_one_line_says_what_is_missing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        return None if name == "foxglove" else real(name)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    line = missing_view("telemetry", "--telemetry")
    assert line is not None and "\n" not in line
    assert "foxglove-sdk" in line and "aebd[view]" in line
    with pytest.raises(TelemetryError, match="foxglove-sdk"):
        Telemetry("8765", None)


def test_the_daemon_without_the_extra_says_so_and_exits_2(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    from aebd.runtime.daemon import EXIT_USAGE, RunOptions, run_daemon

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name in ("foxglove", "mcap") else real(name),
    )
    for opts in (
        RunOptions(interface="virtual", channel="aebd-no-extra", telemetry="8765"),
        RunOptions(interface="virtual", channel="aebd-no-extra", record_mcap=Path("x.mcap")),
    ):
        caplog.clear()
        with caplog.at_level("ERROR", logger="aebd"):
            assert run_daemon(opts) == EXIT_USAGE
        errors = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
        assert len(errors) == 1 and "aebd[view]" in errors[0], errors


def test_an_unwritable_recording_and_an_unreachable_server_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from aebd.cli import main as aebd_main

    with pytest.raises(TelemetryError, match="cannot write"):
        Telemetry(None, tmp_path / "no" / "such" / "x.mcap")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert aebd_main(["monitor", "--telemetry", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aebd monitor: error: ws://127.0.0.1:"), err
