"""The control cycle's side of telemetry: a bounded drop-oldest queue of references.

:class:`TelemetryTap` is the cycle's observer (:attr:`aebd.runtime.cycle.ControlCycle.
observer`): after every cycle it is called with the time and the cycle, and it appends a
tuple of references (the frozen ``Inputs``/``Outputs`` the cycle made anyway, nothing
copied, nothing formatted) when one is due:

* ``cycle`` records decimated to :data:`CYCLE_PERIOD_US` (50 Hz: the first cycle of each
  20 ms of the cycle's own clock), and every cycle whose state or fault flags changed;
* ``event`` records at each such change;
* ``rates`` records every :data:`RATES_PERIOD_US` (1 s): the input stage and the cycle,
  whose counts and counters the consumer reads (:func:`rx_counts`), with the tap's drops;
* ``tracks`` records whenever a track radar's selector made a new selection;
* ``can`` records of the raw frames, from :meth:`rx` / :meth:`tx` (the tap is a frame
  recorder too, for MCAP files).

The queue is a ``deque`` with a ``maxlen``: when it is full the oldest record goes and
:attr:`dropped` counts it. A consumer (:mod:`aebd.telemetry.publisher`) takes the records
in its own thread; appending and ``popleft`` on a deque are atomic, so no lock is taken.
Nothing here blocks or does I/O.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Final, Protocol

from aebd.core.types import Inputs, Outputs

#: The cycle channel's period (50 Hz), in microseconds of the cycle's clock.
CYCLE_PERIOD_US: Final = 20_000
#: The rates channel's period (1 Hz).
RATES_PERIOD_US: Final = 1_000_000
#: Records held for a live consumer (about 2 s of a busy bus's frames and cycles).
DEFAULT_QUEUE_LEN: Final = 8192

Record = tuple[Any, ...]


class CycleView(Protocol):
    """What the tap reads of the cycle (:class:`aebd.runtime.cycle.ControlCycle`)."""

    @property
    def core_inputs(self) -> Inputs | None: ...

    @property
    def last_outputs(self) -> Outputs | None: ...

    @property
    def fault_flags(self) -> int: ...

    @property
    def inputs(self) -> object: ...

    def counters(self) -> object: ...


class TelemetryTap:
    """See the module docstring. ``queue_len`` None: unbounded (a replay, drained after
    every cycle); ``frames``: keep the raw frames (MCAP) or not (live only)."""

    __slots__ = (
        "_bin",
        "_flags",
        "_queue",
        "_rates_bin",
        "_selection",
        "_stage",
        "_state",
        "_tracks",
        "dropped",
        "frames",
        "queue_len",
    )

    def __init__(self, queue_len: int | None = DEFAULT_QUEUE_LEN, frames: bool = True) -> None:
        self._queue: deque[Record] = deque(maxlen=queue_len)
        self.queue_len = queue_len
        self.frames = frames
        self.dropped = 0
        self._bin = -1
        self._rates_bin = -1
        self._state: object = None
        self._flags = -1
        self._selection: object = None
        self._stage: object = None
        self._tracks = False

    def _put(self, record: Record) -> None:
        queue = self._queue
        if len(queue) == self.queue_len:
            self.dropped += 1
        queue.append(record)

    def __call__(self, now_s: float, cycle: CycleView) -> None:
        """After a cycle at ``now_s``: append what is due (see the module docstring)."""
        out = cycle.last_outputs
        inputs = cycle.core_inputs
        if out is None or inputs is None:
            return
        t_us = round(now_s * 1e6)
        flags = cycle.fault_flags
        state = out.state
        changed = state is not self._state or flags != self._flags
        if changed:
            self._put(("event", now_s, self._state, out, self._flags, flags))
            self._state = state
            self._flags = flags
        k = t_us // CYCLE_PERIOD_US
        if changed or k != self._bin:
            self._bin = k
            self._put(("cycle", now_s, inputs, out, flags))
        stage = cycle.inputs
        if stage is not self._stage:  # once: does this stage select among radar tracks?
            self._stage = stage
            self._tracks = hasattr(stage, "selection")
        selection = stage.selection if self._tracks else None  # type: ignore[attr-defined]
        if selection is not self._selection:
            self._selection = selection
            if selection is not None:
                tracks = getattr(stage, "selector_state", None)
                self._put(("tracks", now_s, selection, tracks, inputs.ego_speed_mps))
        r = t_us // RATES_PERIOD_US
        if r != self._rates_bin:
            self._rates_bin = r
            # the counts are read by the consumer (plain ints: safe to read from its thread),
            # not here: a snapshot of every message's counters is too long for the cycle
            self._put(("rates", now_s, stage, cycle))

    def rx(self, arbitration_id: int, data: bytes, t_s: float, channel: str | None = None) -> None:
        if self.frames:
            self._put(("can", t_s, arbitration_id, bytes(data), True, channel))

    def tx(self, arbitration_id: int, data: bytes, t_s: float, channel: str | None = None) -> None:
        if self.frames:
            self._put(("can", t_s, arbitration_id, bytes(data), False, channel))

    def close(self) -> None:
        """(A frame recorder's close: the publisher owns the sinks.)"""

    def take(self) -> list[Record]:
        """Every record held, oldest first (the consumer's side)."""
        queue = self._queue
        out: list[Record] = []
        pop = queue.popleft
        for _ in range(len(queue)):
            out.append(pop())
        return out

    def __len__(self) -> int:
        return len(self._queue)


def rx_counts(stage: object) -> dict[str, dict[str, int]]:
    """Per input message, the receiver's counts (the ICD monitor's or a profile's)."""
    monitor = getattr(stage, "monitor", None)
    if monitor is not None:
        stats = monitor.stats()
        return {
            m.name: {
                "frames_ok": m.frames_ok,
                "crc_errors": m.crc_errors,
                "counter_errors": m.counter_errors,
                "dlc_errors": m.dlc_errors,
                "range_errors": m.range_errors,
                "error_count": m.error_count,
                "valid": int(m.valid),
            }
            for m in stats.messages
        }
    receiver = getattr(stage, "receiver", None)
    if receiver is None:
        return {}
    counts: dict[str, dict[str, int]] = {}
    for name in sorted(set(receiver.codec.received_messages().values())):
        try:
            counts[name] = dict(receiver.counts(name))
        except KeyError:
            continue
    return counts
