"""The consumer side: the tap's records as JSON messages to the sinks, in a thread of its own
(live) or after every cycle (replay).

The thread wakes every :data:`PUMP_PERIOD_S` (a live view needs no more than 20 batches a
second) and takes everything the tap holds: the cycle thread never waits for it, and the
work it does between two wakes is short (a few JSON messages), which keeps what it takes
of the interpreter from the 500 Hz loop small (bench/bench_cycle.py --telemetry).
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Iterator, Sequence
from typing import Any, Final

from aebd.telemetry.records import (
    can_message,
    cycle_message,
    event_messages,
    rates_message,
    tracks_message,
)
from aebd.telemetry.schemas import (
    CAN_TOPIC,
    CYCLE_TOPIC,
    EVENTS_TOPIC,
    RATES_TOPIC,
    TRACKS_TOPIC,
    log_time_ns,
)
from aebd.telemetry.sinks import Sink
from aebd.telemetry.tap import Record, TelemetryTap, rx_counts

log = logging.getLogger("aebd")

PUMP_PERIOD_S: Final = 0.05

_dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=False).encode


class Publisher:
    """Turns :class:`TelemetryTap` records into messages for ``sinks``."""

    def __init__(self, tap: TelemetryTap, sinks: Sequence[Sink]) -> None:
        self.tap = tap
        self.sinks = list(sinks)
        self.messages = 0
        self.errors = 0
        self._last_rates: tuple[float, dict[str, dict[str, int]]] | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def messages_of(self, rec: Record) -> Iterator[tuple[str, float, dict[str, Any]]]:
        kind = rec[0]
        t_s = rec[1]
        if kind == "cycle":
            yield CYCLE_TOPIC, t_s, cycle_message(t_s, rec[2], rec[3], rec[4])
        elif kind == "can":
            yield CAN_TOPIC, t_s, can_message(t_s, rec[2], rec[3], rec[4], rec[5])
        elif kind == "event":
            for msg in event_messages(t_s, rec[2], rec[3], rec[4], rec[5]):
                yield EVENTS_TOPIC, t_s, msg
        elif kind == "rates":
            counts = rx_counts(rec[2])
            msg = rates_message(t_s, counts, rec[3].counters(), self.tap.dropped, self._last_rates)
            self._last_rates = (t_s, counts)
            yield RATES_TOPIC, t_s, msg
        elif kind == "tracks":
            yield TRACKS_TOPIC, t_s, tracks_message(t_s, rec[2], rec[3], rec[4])

    def pump(self) -> int:
        """Publish everything the tap holds; the number of messages written."""
        n = 0
        sinks = self.sinks
        for rec in self.tap.take():
            for topic, t_s, msg in self.messages_of(rec):
                data = _dumps(msg).encode()
                t_ns = log_time_ns(t_s)
                for sink in sinks:
                    if sink.wants(topic):
                        sink.write(topic, t_ns, data)
                n += 1
        self.messages += n
        return n

    def after_cycle(self, now_s: float) -> None:
        """A replay's callback: publish at once (deterministic, nothing dropped)."""
        self.pump()

    def start(self) -> None:
        """Serve the sinks from a daemon thread until :meth:`close`."""
        self._thread = threading.Thread(target=self._run, name="aebd-telemetry", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        wait = self._stop.wait
        while not wait(PUMP_PERIOD_S):
            try:
                self.pump()
            except Exception as exc:  # a sink failing must not stop the daemon
                self.errors += 1
                if self.errors == 1 or self.errors % 1000 == 0:
                    log.error("telemetry: %s (%d errors)", exc, self.errors)

    def close(self) -> None:
        """Stop the thread, publish what is left, close the sinks."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        try:
            self.pump()
        finally:
            for sink in self.sinks:
                try:
                    sink.close()
                except Exception as exc:
                    log.error("telemetry: closing %s: %s", type(sink).__name__, exc)
