"""Recognising our own transmissions when the bus hands them back to us.

python-can's ``udp_multicast`` delivers every datagram to every member of the group, including
the sender (IP multicast loopback), and marks it ``is_rx``; ``receive_own_messages`` cannot be
switched off there. socketcan with ``receive_own_messages=False`` does not echo (the kernel
filters per socket); its ``is_rx`` is False for any frame sent from this host, by any process,
so it cannot tell our frames from a local simulator's. A frame with one of our identifiers that
is not such an echo is impersonation (FAULT_FLAGS bit 7), so an echoing bus needs this filter:
it remembers the last frames we sent and consumes one match per echo. A forged copy of one of
the last few frames we sent would pass as an echo; with the rolling COUNTER and CRC that is a
replay of a frame a few ms old, which the filter cannot tell from an echo.
"""

from __future__ import annotations

from collections import deque

#: Interfaces known to hand our own frames back.
ECHOING_INTERFACES = frozenset({"udp_multicast"})


def bus_echoes(interface: str, bus_args: dict[str, object] | None = None) -> bool:
    """Whether frames we send come back on this interface."""
    if bus_args and bus_args.get("receive_own_messages") is True:
        return True
    return interface in ECHOING_INTERFACES


class EchoFilter:
    """Remembers the last ``depth`` frames sent; :meth:`is_echo` consumes one match."""

    __slots__ = ("_pending", "enabled")

    def __init__(self, enabled: bool, depth: int = 32) -> None:
        self.enabled = enabled
        self._pending: deque[tuple[int, bytes]] = deque(maxlen=depth)

    def sent(self, arbitration_id: int, data: bytes) -> None:
        if self.enabled:
            self._pending.append((arbitration_id, bytes(data)))

    def is_echo(self, arbitration_id: int, data: bytes) -> bool:
        if not self.enabled or not self._pending:
            return False
        key = (arbitration_id, bytes(data))
        try:
            self._pending.remove(key)
        except ValueError:
            return False
        return True
