"""Comparing replayed AEB outputs with the logged ones, signal by signal.

Both sides are queued per message and paired in order. Each frame carries the cycle it
belongs to: a replayed frame its cycle number (the SIM_TICK in lockstep), a logged frame the
cycle of the clock event before it (the last SIM_CLOCK, or the AEB_BRAKE_CMD it follows).
A logged frame is paired with a replayed one of the same cycle or the one before (a logged
answer may arrive one cycle late); frames left without partner are counted as unmatched,
not as mismatches. A logged frame that repeats the previous logged frame of its message byte
for byte is a repeated answer (a repeated SIM_CLOCK) and is not compared again.

A mismatch is reported per DBC signal (CRC and COUNTER included, so matching means bit for
bit); bits outside every signal show up as the pseudo-signal ``payload``.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any, Final

#: Pending frames kept per side and message before the oldest is given up as unmatched.
MAX_PENDING: Final = 64


@dataclass(frozen=True, slots=True, init=False)
class Where:
    """A position in the replay: the cycle (SIM_TICK in lockstep), its time and log line.

    One per output frame: the explicit ``__init__`` keeps it cheap under mypyc."""

    cycle: int
    t_s: float
    line: int | None = None
    tick: int | None = None

    def __init__(
        self, cycle: int, t_s: float, line: int | None = None, tick: int | None = None
    ) -> None:
        object.__setattr__(self, "cycle", cycle)
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "line", line)
        object.__setattr__(self, "tick", tick)

    def describe(self) -> str:
        at = f"tick {self.tick}" if self.tick is not None else f"cycle {self.cycle}"
        text = f"{at} (t = {self.t_s:.6f} s)"
        return text + (f", log line {self.line}" if self.line is not None else "")


@dataclass(frozen=True, slots=True)
class Divergence:
    message: str
    signal: str
    logged: str
    replayed: str
    where: Where

    def describe(self) -> str:
        return (
            f"first divergence at {self.where.describe()}: {self.message}.{self.signal} "
            f"logged {self.logged}, replayed {self.replayed}"
        )


@dataclass(frozen=True, slots=True)
class Comparison:
    """The outcome of :class:`Comparator`: ``matches`` when something was compared and
    no compared frame differed."""

    compared: dict[str, int]
    mismatched_frames: dict[str, int]
    mismatches_by_signal: dict[str, int]
    unmatched_logged: dict[str, int]
    unmatched_replayed: dict[str, int]
    repeated_logged: int
    first: Divergence | None

    @property
    def frames_compared(self) -> int:
        return sum(self.compared.values())

    @property
    def matches(self) -> bool:
        return self.frames_compared > 0 and self.first is None

    def summary_lines(self) -> list[str]:
        lines = []
        for name in sorted(
            set(self.compared) | set(self.unmatched_logged) | set(self.unmatched_replayed)
        ):
            lines.append(
                f"{name}: {self.compared.get(name, 0)} frames compared, "
                f"{self.mismatched_frames.get(name, 0)} differ, "
                f"{self.unmatched_logged.get(name, 0)} logged without replayed partner, "
                f"{self.unmatched_replayed.get(name, 0)} replayed without logged partner"
            )
        if self.repeated_logged:
            lines.append(f"{self.repeated_logged} repeated logged answers not compared again")
        if self.mismatches_by_signal:
            per = ", ".join(f"{k} {v}" for k, v in sorted(self.mismatches_by_signal.items()))
            lines.append(f"mismatches per signal: {per}")
        return lines


@dataclass(slots=True)
class _Side:
    queue: deque[tuple[bytes, Where]] = field(default_factory=deque)
    unmatched: int = 0


class Comparator:
    """Pairs logged and replayed output frames; see the module docstring."""

    def __init__(
        self,
        dbc: Any,
        output_ids: frozenset[int],
        max_pending: int = MAX_PENDING,
        ignore: frozenset[str] = frozenset(),
    ) -> None:
        """``ignore``: DBC signal names not compared (``{"CRC", "COUNTER"}`` for a log that
        does not start with the daemon, whose counters are then out of step)."""
        self._dbc = dbc  # cantools database, for signal-level reports
        self._ignore = ignore
        self._names: dict[int, str] = {}
        for frame_id in output_ids:
            try:
                self._names[frame_id] = str(dbc.get_message_by_frame_id(frame_id).name)
            except KeyError:
                self._names[frame_id] = f"{frame_id:#05x}"
        self._layouts = {i: _layout(dbc, i) for i in output_ids}
        self._max_pending = max_pending
        self._logged: dict[int, _Side] = {i: _Side() for i in output_ids}
        self._replayed: dict[int, _Side] = {i: _Side() for i in output_ids}
        self._last_logged: dict[int, bytes] = {}
        # a plain dict: it counts every compared frame (a Counter is a slow generic call)
        self._compared: dict[str, int] = dict.fromkeys(self._names.values(), 0)
        self._mismatched: Counter[str] = Counter()
        self._by_signal: Counter[str] = Counter()
        self._repeated = 0
        self._first: Divergence | None = None

    @property
    def diverged(self) -> bool:
        return self._first is not None

    def logged(self, arbitration_id: int, data: bytes, where: Where) -> None:
        side = self._logged.get(arbitration_id)
        if side is None:
            return
        if self._last_logged.get(arbitration_id) == data:
            self._repeated += 1
            return
        self._last_logged[arbitration_id] = data
        self._push(side, data, where)
        self._pair(arbitration_id)

    def replayed(self, arbitration_id: int, data: bytes, where: Where) -> None:
        side = self._replayed.get(arbitration_id)
        if side is None:
            return
        self._push(side, data, where)
        self._pair(arbitration_id)

    def result(self) -> Comparison:
        """The comparison so far; frames still waiting for a partner count as unmatched."""

        def left(sides: dict[int, _Side]) -> dict[str, int]:
            out = {self._names[i]: s.unmatched + len(s.queue) for i, s in sides.items()}
            return {k: v for k, v in out.items() if v}

        return Comparison(
            compared={k: v for k, v in self._compared.items() if v},
            mismatched_frames=dict(self._mismatched),
            mismatches_by_signal=dict(self._by_signal),
            unmatched_logged=left(self._logged),
            unmatched_replayed=left(self._replayed),
            repeated_logged=self._repeated,
            first=self._first,
        )

    def _push(self, side: _Side, data: bytes, where: Where) -> None:
        side.queue.append((data, where))
        if len(side.queue) > self._max_pending:
            side.queue.popleft()
            side.unmatched += 1

    def _pair(self, arbitration_id: int) -> None:
        logged, replayed = self._logged[arbitration_id], self._replayed[arbitration_id]
        if not logged.queue or not replayed.queue:
            return
        while logged.queue and replayed.queue:
            log_data, log_where = logged.queue[0]
            rep_data, rep_where = replayed.queue[0]
            if log_where.cycle < rep_where.cycle:
                logged.queue.popleft()
                logged.unmatched += 1
            elif log_where.cycle > rep_where.cycle + 1:
                replayed.queue.popleft()
                replayed.unmatched += 1
            else:
                logged.queue.popleft()
                replayed.queue.popleft()
                where = Where(rep_where.cycle, rep_where.t_s, log_where.line, rep_where.tick)
                self._check(arbitration_id, log_data, rep_data, where)

    def _check(self, arbitration_id: int, logged: bytes, replayed: bytes, where: Where) -> None:
        name = self._names[arbitration_id]
        self._compared[name] += 1
        if logged == replayed:
            return
        changed = self._changed_signals(arbitration_id, logged, replayed)
        if self._ignore:
            changed = [c for c in changed if c not in self._ignore]
            if not changed:
                return
        self._mismatched[name] += 1
        if self._first is None:  # values (a full decode) only for the first divergence
            diffs = self._signal_diffs(arbitration_id, logged, replayed)
            diffs = [d for d in diffs if d[0] not in self._ignore] or diffs
            signal, log_value, rep_value = diffs[0]
            self._first = Divergence(name, signal, log_value, rep_value, where)
        for signal in changed:
            self._by_signal[f"{name}.{signal}"] += 1

    def _changed_signals(self, arbitration_id: int, logged: bytes, replayed: bytes) -> list[str]:
        """Signals whose bits differ (bit masks from the DBC: cheap on long divergences)."""
        layout = self._layouts.get(arbitration_id)
        if layout is None or len(logged) != len(replayed):
            return ["payload"]
        xor = int.from_bytes(logged, "little") ^ int.from_bytes(replayed, "little")
        changed = [n for n, shift, mask in layout if (xor >> shift) & mask]
        return changed or ["payload"]

    def _signal_diffs(
        self, arbitration_id: int, logged: bytes, replayed: bytes
    ) -> list[tuple[str, str, str]]:
        try:
            message = self._dbc.get_message_by_frame_id(arbitration_id)
            a = message.decode(logged, decode_choices=False, scaling=True)
            b = message.decode(replayed, decode_choices=False, scaling=True)
        except Exception:  # a truncated or garbled logged frame: report the bytes
            return [("payload", logged.hex().upper(), replayed.hex().upper())]
        order = [s.name for s in message.signals]
        # The meaningful signals first, CRC and COUNTER (which follow any change) last.
        order.sort(key=lambda n: n in ("CRC", "COUNTER"))
        diffs = [
            (n, _show(message, n, a.get(n)), _show(message, n, b.get(n)))
            for n in order
            if a.get(n) != b.get(n)
        ]
        return diffs or [("payload", logged.hex().upper(), replayed.hex().upper())]


def _layout(dbc: Any, frame_id: int) -> list[tuple[str, int, int]] | None:
    """(signal, shift, mask) on the little-endian payload word, meaningful signals first and
    CRC/COUNTER last; None if the message is not in the DBC or not all Intel order."""
    try:
        message = dbc.get_message_by_frame_id(frame_id)
    except KeyError:
        return None
    if any(sig.byte_order != "little_endian" for sig in message.signals):
        return None
    layout = [(sig.name, sig.start, (1 << sig.length) - 1) for sig in message.signals]
    layout.sort(key=lambda entry: entry[0] in ("CRC", "COUNTER"))
    return layout


def _show(message: Any, signal: str, value: object) -> str:
    """``1 (RECOVERY)`` for a signal with choices, ``3.14`` otherwise."""
    text = f"{value:g}" if isinstance(value, int | float) else str(value)
    try:
        choices = message.get_signal_by_name(signal).choices or {}
    except KeyError:
        return text
    name = choices.get(value) if isinstance(value, int) else None
    return f"{text} ({name})" if name is not None else text
