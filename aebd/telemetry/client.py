"""A plain client of the Foxglove WebSocket protocol (``websockets``): subscribe to topics,
yield their JSON messages. ``aebd monitor`` and the tests read the live stream with it.

The protocol (the SDK's ``foxglove.sdk.v1``): the server sends ``serverInfo`` and
``advertise`` (channels: id, topic, encoding, schema) as JSON text; the client sends
``subscribe`` with its own subscription ids; each message then comes as a binary frame:
opcode 1, subscription id (uint32 LE), log time (uint64 LE, ns), the payload.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Iterator
from contextlib import ExitStack
from typing import Any, Final

SUBPROTOCOL: Final = "foxglove.sdk.v1"
_MESSAGE_DATA: Final = 0x01
_HEADER: Final = struct.Struct("<BIQ")


class ClientError(Exception):
    """One line: the server cannot be reached or broke the protocol."""


class TelemetryClient:
    """Connected to ``url`` (``ws://HOST:PORT``), subscribed to ``topics`` once they are
    advertised; iterate :meth:`messages`."""

    def __init__(self, url: str, topics: Iterable[str], open_timeout_s: float = 5.0) -> None:
        try:
            from websockets.sync.client import connect
            from websockets.typing import Subprotocol
        except ImportError:
            raise ClientError(
                "reading telemetry needs websockets (the 'view' extra: pip install 'aebd[view]')"
            ) from None
        self.url = url
        self._want = set(topics)
        self._topic_of: dict[int, str] = {}
        #: the server's ``serverInfo`` (its name and capabilities), once received
        self.server_info: dict[str, Any] = {}
        self._next_id = 1
        self._stack = ExitStack()
        try:
            self._ws: Any = self._stack.enter_context(
                connect(
                    url,
                    subprotocols=[Subprotocol(SUBPROTOCOL)],
                    open_timeout=open_timeout_s,
                    max_size=None,
                )
            )
        except (OSError, TimeoutError) as exc:
            raise ClientError(f"{url}: cannot connect: {exc}") from None
        except Exception as exc:  # the library's handshake errors
            raise ClientError(f"{url}: not a Foxglove WebSocket server: {exc}") from None

    def _control(self, text: str) -> None:
        msg = json.loads(text)
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        if msg.get("op") != "advertise":
            return
        subs = []
        for ch in msg.get("channels", []):
            if ch.get("topic") in self._want:
                sub_id = self._next_id
                self._next_id += 1
                self._topic_of[sub_id] = ch["topic"]
                subs.append({"id": sub_id, "channelId": ch["id"]})
        if subs:
            self._ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def messages(self, timeout_s: float | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, log_time_ns, decoded JSON)`` as they come; stops when the server
        closes; TimeoutError when nothing comes for ``timeout_s``."""
        from websockets.exceptions import ConnectionClosed

        while True:
            try:
                frame = self._ws.recv(timeout=timeout_s)
            except ConnectionClosed:
                return
            if isinstance(frame, str):
                self._control(frame)
                continue
            if len(frame) < _HEADER.size or frame[0] != _MESSAGE_DATA:
                continue
            _, sub_id, log_time = _HEADER.unpack_from(frame)
            topic = self._topic_of.get(sub_id)
            if topic is not None:
                yield topic, log_time, json.loads(frame[_HEADER.size :])

    def close(self) -> None:
        self._stack.close()
