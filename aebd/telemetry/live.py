"""Wiring telemetry into a run or a replay: ``--telemetry [HOST:]PORT``, ``--record-mcap``,
``--mcap`` (the daemon and the replay call these few functions and nothing else here)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

from aebd.telemetry.extra import missing_view
from aebd.telemetry.publisher import Publisher
from aebd.telemetry.schemas import LIVE_TOPICS
from aebd.telemetry.sinks import FoxgloveSink, McapSink, Sink, TelemetryError, parse_endpoint
from aebd.telemetry.tap import DEFAULT_QUEUE_LEN, TelemetryTap

#: A recording's queue: deeper than the live one (raw frames of a busy bus for 4 s).
RECORDING_QUEUE_LEN: Final = 65536


class Telemetry:
    """A tap, its publisher thread and the sinks of one daemon run."""

    def __init__(self, endpoint: str | None, mcap_path: Path | None) -> None:
        for option, feature, given in (
            ("--telemetry", "telemetry", endpoint),
            ("--record-mcap", "mcap", mcap_path),
        ):
            if given is not None:
                missing = missing_view(feature, option)
                if missing:
                    raise TelemetryError(missing)
        sinks: list[Sink] = []
        self.server: FoxgloveSink | None = None
        if endpoint is not None:
            host, port = parse_endpoint(endpoint)
            self.server = FoxgloveSink(host, port)
            self.server.advertise(LIVE_TOPICS)
            sinks.append(self.server)
        if mcap_path is not None:
            try:
                sinks.append(McapSink(mcap_path))
            except TelemetryError:
                if self.server is not None:
                    self.server.close()
                raise
        queue_len = RECORDING_QUEUE_LEN if mcap_path is not None else DEFAULT_QUEUE_LEN
        self.tap = TelemetryTap(queue_len, frames=mcap_path is not None)
        self.publisher = Publisher(self.tap, sinks)

    def describe(self) -> str:
        parts = []
        if self.server is not None:
            parts.append(f"telemetry on ws://{self.server.host}:{self.server.port}")
        for sink in self.publisher.sinks:
            if isinstance(sink, McapSink):
                parts.append(f"MCAP to {sink.path}")
        return ", ".join(parts)

    def attach(self, cycle: Any, recorder: Any) -> Any:
        """Observe ``cycle``, start the thread; the frame recorder to use (``recorder`` and
        the tap, when the raw frames are recorded)."""
        cycle.observer = self.tap
        self.publisher.start()
        if not self.tap.frames:
            return recorder
        return self.tap if recorder is None else TeeRecorder(recorder, self.tap)

    def close(self) -> None:
        self.publisher.close()


class TeeRecorder:
    """Two frame recorders as one (``--log`` or ``--out``, and the MCAP's raw frames): the
    same arguments to both (a replay's sink takes no channel, a daemon's recorder may)."""

    def __init__(self, first: Any, second: Any) -> None:
        self._a = first
        self._b = second

    def rx(self, *frame: Any) -> None:
        self._a.rx(*frame)
        self._b.rx(*frame)

    def tx(self, *frame: Any) -> None:
        self._a.tx(*frame)
        self._b.tx(*frame)

    def close(self) -> None:
        self._a.close()
        self._b.close()

    def __getattr__(self, name: str) -> Any:  # dropped, error: the first's (the --log's)
        return getattr(self._a, name)


class ReplayRecording:
    """``aebd replay --mcap``: an unbounded tap drained after every cycle into the file."""

    def __init__(self, path: Path) -> None:
        missing = missing_view("mcap", "--mcap")
        if missing:
            raise TelemetryError(missing)
        self.tap = TelemetryTap(None, frames=True)
        self.publisher = Publisher(self.tap, [McapSink(path)])

    def close(self) -> None:
        self.publisher.close()

    def frames(self, out: Any) -> Any:
        """The replay's frame sink: ``out`` (``--out``'s, or None) and the raw frames."""
        return self.tap if out is None else TeeRecorder(out, self.tap)
