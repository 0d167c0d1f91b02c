"""Several CAN channels as one python-can bus: a car's powertrain and radar buses, say.

:class:`MultiBus` wraps one opened bus per channel role. Each message it hands over says
which role it came from, in ``msg.channel``. It sends each message on its role's bus (a
message with no role goes to ``tx_role``, the profile's command channel). The loops
therefore stay single-bus code.

- **Receiving.** It waits on all the channels at once, with ``select`` on their sockets
  where every bus has one (socketcan, udp_multicast; ``select(2)`` itself: epoll's timeout
  is whole milliseconds). Otherwise it polls them in turn,
  at most 0.5 ms apart. Receiving is round robin, so a busy channel cannot starve a quiet
  one.
- **Filters.** A bus filtering in software would answer ``recv(0)`` with None for a frame
  that fails its filter, as if nothing were pending (issue 14, defect 1). So, as for one
  bus, those filters are taken over (:func:`aebd.runtime.drain.take_over_filters`) and
  applied by :class:`~aebd.runtime.busio.BusIO` through :meth:`MultiBus.accepts`. Kernel
  filters stay where they are.
- **Clock.** Every frame is stamped on one clock by the loop that receives it. A channel
  that goes silent shows as stale messages: FAULT.
"""

from __future__ import annotations

import selectors
import time
from collections.abc import Mapping

import can

from aebd.runtime.drain import take_over_filters


class MultiBus(can.BusABC):
    """The buses of several channel roles behind one ``recv``/``send``; see above."""

    def __init__(
        self,
        buses: Mapping[str, can.BusABC],
        tx_role: str,
        channel_names: Mapping[str, str] | None = None,
    ) -> None:
        """``channel_names``: role -> the interface's channel name (what a log records)."""
        if tx_role not in buses:
            raise ValueError(f"tx_role {tx_role!r} is not one of {sorted(buses)}")
        self._names = {r: (channel_names or {}).get(r, r) for r in buses}
        self._role_filters = {role: take_over_filters(bus) for role, bus in buses.items()}
        self._roles = list(buses)
        self._buses = dict(buses)
        self._tx_role = tx_role
        self._next = 0
        self._selector: selectors.BaseSelector | None = None
        try:
            # select(2), not the default epoll: EpollSelector rounds its timeout up to whole
            # milliseconds, which made a blocking receive with the next deadline as its
            # timeout (the radar-triggered loop) wake up to 1 ms late; a handful of sockets
            sel: selectors.BaseSelector = selectors.SelectSelector()
            for role, bus in self._buses.items():
                sel.register(bus.fileno(), selectors.EVENT_READ, role)
            self._selector = sel
        except (NotImplementedError, AttributeError, OSError, ValueError):
            self._selector = None
        self.channel_info = " + ".join(f"{r}:{b.channel_info}" for r, b in self._buses.items())
        super().__init__(channel=self.channel_info)

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(self._roles)

    def bus(self, role: str) -> can.BusABC:
        return self._buses[role]

    def accepts(self, msg: can.Message) -> bool:
        """Whether ``msg`` passes the receive filter of the role it came on."""
        rx_filter = self._role_filters.get(str(msg.channel))
        return rx_filter is None or rx_filter.accepts(msg.arbitration_id, msg.is_extended_id)

    def channel_name(self, role: str) -> str:
        """The interface channel of ``role`` (``can1``, a multicast group, ...)."""
        return self._names.get(role, role)

    @property
    def tx_channel_name(self) -> str:
        return self._names[self._tx_role]

    def _poll_once(self) -> can.Message | None:
        n = len(self._roles)
        for i in range(n):
            role = self._roles[(self._next + i) % n]
            msg = self._buses[role].recv(0.0)
            if msg is not None:
                self._next = (self._next + i + 1) % n
                msg.channel = role
                return msg
        return None

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self._poll_once()
        if msg is not None or timeout == 0.0:
            return msg, False
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            remaining = None if deadline is None else deadline - time.monotonic()
            if remaining is not None and remaining <= 0.0:
                return None, False
            if self._selector is not None:
                self._selector.select(remaining)
            else:
                time.sleep(0.0005 if remaining is None else min(0.0005, remaining))
            msg = self._poll_once()
            if msg is not None:
                return msg, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        role = msg.channel if isinstance(msg.channel, str) and msg.channel in self._buses else None
        self._buses[role or self._tx_role].send(msg, timeout=timeout)

    def shutdown(self) -> None:
        for bus in self._buses.values():
            try:
                bus.shutdown()
            except Exception:
                continue
        if self._selector is not None:
            self._selector.close()
        super().shutdown()
