"""Where telemetry messages go: an MCAP file (``mcap``) or a Foxglove WebSocket server
(``foxglove-sdk``). Both take ``write(topic, log_time_ns, json_bytes)``; the libraries are
imported here only, when a sink is opened (the ``view`` extra)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, BinaryIO, Final, Protocol

from aebd.telemetry.schemas import CAN_TOPIC, SCHEMAS

DEFAULT_HOST: Final = "127.0.0.1"


class TelemetryError(Exception):
    """One line: a sink that cannot be opened (file, port, missing library)."""


def parse_endpoint(text: str) -> tuple[str, int]:
    """``PORT`` or ``HOST:PORT`` (host default 127.0.0.1); TelemetryError if malformed."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    host = host.strip("[]") or DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise TelemetryError(f"--telemetry {text}: expected [HOST:]PORT with PORT 0..65535")
    return host, number


class Sink(Protocol):
    def wants(self, topic: str) -> bool: ...

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None: ...

    def close(self) -> None: ...


def _schema_bytes(topic: str) -> tuple[str, bytes]:
    name, schema = SCHEMAS[topic]
    return name, json.dumps(schema, separators=(",", ":")).encode()


class McapSink:
    """Every channel (the raw CAN frames included) into one MCAP file, JSON messages with
    their JSON schemas: Foxglove and PlotJuggler open it as it is."""

    def __init__(self, path: Path, topics: tuple[str, ...] | None = None) -> None:
        try:
            from mcap.writer import Writer
        except ImportError:
            raise TelemetryError(
                f"{path}: writing MCAP needs mcap (the 'view' extra: pip install 'aebd[view]')"
            ) from None
        try:
            self._file: BinaryIO = open(path, "wb")  # noqa: SIM115 (closed by close())
        except OSError as exc:
            raise TelemetryError(f"{path}: cannot write: {exc.strerror or exc}") from None
        self.path = path
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="aebd")
        self._channels: dict[str, int] = {}
        self._seq = 0
        for topic in topics if topics is not None else tuple(SCHEMAS):
            self.channel(topic)

    def channel(self, topic: str, schema: tuple[str, bytes] | None = None) -> int:
        """The channel id of ``topic`` (registered with its schema the first time)."""
        cid = self._channels.get(topic)
        if cid is None:
            name, data = schema if schema is not None else _schema_bytes(topic)
            sid = self._writer.register_schema(name=name, encoding="jsonschema", data=data)
            cid = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            self._channels[topic] = cid
        return cid

    def wants(self, topic: str) -> bool:
        return True

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        self._seq += 1
        self._writer.add_message(
            channel_id=self.channel(topic),
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns,
            sequence=self._seq,
        )

    def close(self) -> None:
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        finally:
            self._file.close()


class FoxgloveSink:
    """A Foxglove WebSocket server (``foxglove-sdk``) in its own context: the live channels,
    no capabilities (no publishing, parameters or services from clients: read only). The
    SDK serves the clients from its own threads; a slow client's backlog is the SDK's
    bounded per-client queue (oldest dropped)."""

    def __init__(self, host: str, port: int, name: str = "aebd") -> None:
        try:
            import foxglove
        except ImportError:
            raise TelemetryError(
                "--telemetry needs foxglove-sdk (the 'view' extra: pip install 'aebd[view]')"
            ) from None
        self._ctx = foxglove.Context()
        try:
            self._server: Any = foxglove.start_server(
                name=name, host=host, port=port, capabilities=[], context=self._ctx
            )
        except Exception as exc:  # the SDK raises its own error types (bind failures)
            raise TelemetryError(f"--telemetry {host}:{port}: cannot serve: {exc}") from None
        self.port = int(self._server.port)
        self.host = host
        self._channels: dict[str, Any] = {}
        self._foxglove = foxglove

    def _channel(self, topic: str) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            name, data = _schema_bytes(topic)
            fg = self._foxglove
            ch = fg.Channel(
                topic,
                schema=fg.Schema(name=name, encoding="jsonschema", data=data),
                message_encoding="json",
                context=self._ctx,
            )
            self._channels[topic] = ch
        return ch

    def advertise(self, topics: tuple[str, ...]) -> None:
        for topic in topics:
            self._channel(topic)

    def wants(self, topic: str) -> bool:
        return topic != CAN_TOPIC

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        self._channel(topic).log(data, log_time=log_time_ns)

    def close(self) -> None:
        self._server.stop()
