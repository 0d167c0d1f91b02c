"""A two-endpoint in-process CAN bus for the one-thread closed loop (tests and benchmarks).

:meth:`PairBus.pair` returns two joined :class:`can.BusABC` endpoints: a frame sent on one
is received on the other only (no self-reception), in the order sent, each endpoint queueing
what it is sent in a plain :class:`collections.deque`. Unlike python-can's ``virtual`` bus
there is no channel registry, no lock, no blocking queue and no ``copy.deepcopy`` per frame.

**Single thread, in process only.** The endpoints are not thread-safe, and nothing can
arrive while this thread waits: the peer (e.g. an in-process controller pumped through the
lockstep runner's ``after_clock`` hook) runs in the same thread. On an empty queue
``recv(timeout)`` therefore sleeps ``timeout`` (a real wait, as on a real bus, so a
runner's retry timing stays what it is on ``virtual``) and returns ``None``;
``recv(timeout=None)`` (wait forever) raises :class:`can.CanOperationError` instead of
hanging. What is received depends only on what was sent: runs are deterministic.

**Aliasing rule: send hands the message over.** ``send(msg)`` queues ``msg`` itself, no copy,
stamped ``timestamp`` (``clock()``, wall time by default), ``channel`` and ``is_rx=True``.
From then on it belongs to the receiver: the sender must not mutate it, read it back or send
it again (build a new :class:`can.Message` per send). Both in-process senders do:
hil_sim's lockstep runner and aebd's ``BusIO`` make a fresh message for every frame they
send, repeats and retries included. (``virtual`` deep-copies per receiver instead, which
is most of its cost.)

Receive filters (``can_filters``, :meth:`~can.BusABC.set_filters`) are applied in software,
with python-can's own matching. A frame sent after the peer was shut down is dropped (nobody
listens); sending or receiving on an endpoint that was shut down raises
:class:`can.CanOperationError`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

import can
from can.typechecking import CanFilters


class PairBus(can.BusABC):
    """One endpoint of a pair made by :meth:`pair`; see the module docstring."""

    def __init__(
        self,
        channel: str = "pair",
        *,
        clock: Callable[[], float] = time.time,
        can_filters: CanFilters | None = None,
    ) -> None:
        self.channel = channel
        self.channel_info = f"in-process pair bus {channel!r}"
        self._clock = clock
        self._rx: deque[can.Message] = deque()
        self._peer: PairBus | None = None
        self._open = True
        super().__init__(channel=channel, can_filters=can_filters)

    @classmethod
    def pair(
        cls, channel: str = "pair", *, clock: Callable[[], float] = time.time
    ) -> tuple[PairBus, PairBus]:
        """Two endpoints joined to each other (e.g. simulator side, controller side)."""
        a = cls(channel, clock=clock)
        b = cls(channel, clock=clock)
        a._peer = b
        b._peer = a
        return a, b

    @property
    def pending(self) -> int:
        """Frames queued for this endpoint, not yet received."""
        return len(self._rx)

    def _check_if_open(self) -> None:
        if not self._open:
            raise can.CanOperationError(f"{self.channel_info} is shut down")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Hand ``msg`` over to the peer (never blocks: ``timeout`` is not needed).

        ``msg`` itself is queued, stamped ``timestamp``, ``channel`` and ``is_rx=True``: the
        caller must not touch it after this call (see the module docstring).
        """
        self._check_if_open()
        peer = self._peer
        if peer is None:
            raise can.CanOperationError(f"{self.channel_info} has no peer (use PairBus.pair)")
        if not peer._open:
            return
        msg.timestamp = self._clock()
        msg.channel = self.channel
        msg.is_rx = True
        peer._rx.append(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """As :meth:`can.BusABC.recv`, but what is queued is looked at without the clock.

        The first queued frame that passes the filters is returned, also for ``timeout=0``
        (:meth:`can.BusABC.recv` would give up after one filtered-out frame); only an empty
        queue goes on to :meth:`can.BusABC.recv` (wait, or raise when shut down).
        """
        if self._open:
            rx = self._rx
            matches = self._matches_filters
            while rx:
                msg = rx.popleft()
                if matches(msg):
                    return msg
            if timeout is not None and timeout <= 0.0:
                return None
        return super().recv(timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        self._check_if_open()
        rx = self._rx
        if rx:
            return rx.popleft(), False
        if timeout is None:
            raise can.CanOperationError(
                f"recv(timeout=None) on {self.channel_info} with nothing queued would wait "
                "forever: the peer runs in this thread"
            )
        if timeout > 0.0:
            time.sleep(timeout)  # nothing can arrive meanwhile; wait as a real bus would
        return None, False

    def shutdown(self) -> None:
        """Close this endpoint; what was queued for it is discarded. Safe to call twice."""
        self._open = False
        self._rx.clear()
        super().shutdown()
