"""Where ``aebd monitor`` reads from: the telemetry stream, or the ICD bus itself."""

from __future__ import annotations

import threading
import time
from typing import Any

from aebd.telemetry.client import TelemetryClient
from aebd.telemetry.monitor_model import MonitorModel
from aebd.telemetry.schemas import CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC

TOPICS = (CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC)


def telemetry_source(client: TelemetryClient) -> Any:
    """A source reading ``client`` (connected already) until stopped or the server goes."""

    def read(model: MonitorModel, stop: threading.Event) -> str | None:
        model.source = f"telemetry {client.url}"
        try:
            while not stop.is_set():
                try:
                    for topic, _, msg in client.messages(timeout_s=0.5):
                        model.on_telemetry(topic, msg)
                        if stop.is_set():
                            return None
                    return "the server closed the stream"
                except TimeoutError:
                    continue
            return None
        finally:
            client.close()

    return read


def bus_source(bus: Any, name: str) -> Any:
    """A source reading the ICD bus ``bus`` (open already) until stopped."""

    def read(model: MonitorModel, stop: threading.Event) -> str | None:
        model.source = f"bus {name}"
        try:
            while not stop.is_set():
                msg = bus.recv(0.2)
                if msg is None:
                    model.on_idle(time.monotonic())
                elif not msg.is_error_frame:
                    model.on_frame(msg.arbitration_id, bytes(msg.data), time.monotonic())
            return None
        finally:
            bus.shutdown()

    return read
