"""The receiver's bookkeeping (docs/icd.md, "End-to-end protection"), like a production parser.

Per monitored message (every CRC/COUNTER message of the database whose id is not one of
ours; for aebd the five sensor messages, for the simulator also AEB_BRAKE_CMD/AEB_STATUS):

- A frame with a wrong CRC is discarded. A wrong DLC is treated exactly like a wrong CRC:
  the frame is discarded and it is one error.
- A frame with a good CRC but a value out of range (raw value outside the DBC range, which
  covers the ICD's) is discarded without adding an error (ICD: implausible values are
  FAULT_FLAGS bit 6, not a CRC or counter error); its counter is checked like a good
  frame's (a jump is a counter error) and moves the reference. The latest such frame's
  ``MESSAGE.SIGNAL`` is kept for :meth:`RxMonitor.pop_out_of_range`, which the runtime's
  plausibility check turns into bit 6.
- COUNTER 15 (never sent) is a counter error; the reference is left where it was.
- The first good frame sets the counter reference. After that a counter that does not
  advance by exactly one (mod 15) is a counter error, the frame's values are not used, and
  the reference moves to that frame's counter, so the next good increment is accepted
  again (a single jump costs one error, a frozen counter one error per frame).
- Each error adds one to the message's error count, each good frame takes one off (never
  below zero, never above ten: after any burst the message is valid again after at most
  ten good frames in a row). At five the message becomes invalid; it is valid again when
  the count is back at zero. While invalid, good frames only count down: their values are not used
  (``on_frame`` returns ``MESSAGE_INVALID``); the frame that brings the count back to zero
  makes the message valid and its values are used.
- Stale: no accepted frame for ``min(10 * period, 100 ms)``; age >= timeout (1 ns
  tolerance, so that lockstep times ``k * period`` behave), or a non-finite ``now_s``
  (freshness cannot be shown: fail safe). Start-up (ICD, Receiver): a message never
  received is "not yet received", not stale, until its timeout has passed since the first
  :meth:`RxMonitor.fault_flags` query, which the runtime makes in its first control cycle;
  after that it is stale as above (and before any query, always).
- A frame with one of ``own_tx_ids`` is, by definition, one we did not send (the runtime
  never feeds its own transmissions back): impersonation, held for ``impersonation_hold_s``
  after the last such frame. Its values are never used.
- SIM_CLOCK (and other non-E2E messages) are decoded and returned, not monitored.

``on_frame`` returns ``OK`` exactly when the frame's values were accepted (then
``latest(cls)`` is that message and ``latest_time_s(cls)`` is ``now_s``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final, TypeVar

from aebd import icd

from .database import AebDatabase
from .decoder import DecodeResult, DecodeStatus, decode, decode_table
from .errors import CodecError
from .messages import Message, message_name

M = TypeVar("M", bound=Message)

MESSAGE_INVALID_BIT: Final = int(icd.FaultFlags.MESSAGE_INVALID)
IMPERSONATION_BIT: Final = int(icd.FaultFlags.IMPERSONATION)
_TOLERANCE_S: Final = 1e-9
_OK: Final = DecodeStatus.OK
_OUT_OF_RANGE: Final = DecodeStatus.OUT_OF_RANGE


@dataclass(frozen=True, slots=True)
class MessageStats:
    """Counts for one monitored message since start or :meth:`RxMonitor.reset`."""

    name: str
    frames_ok: int  # accepted (values used)
    crc_errors: int
    counter_errors: int  # sequence errors plus COUNTER = 15
    bad_counter_values: int  # of which COUNTER = 15
    dlc_errors: int
    range_errors: int
    rejected_while_invalid: int  # good frames whose values were not used (message invalid)
    error_count: int
    valid: bool


@dataclass(frozen=True, slots=True)
class RxStats:
    messages: tuple[MessageStats, ...]
    unknown_frames: int
    impersonation_frames: int

    def of(self, message: str | type[Message]) -> MessageStats:
        name = message if isinstance(message, str) else message_name(message)
        for m in self.messages:
            if m.name == name:
                return m
        raise KeyError(name)


class _Track:
    """Mutable per-message receiver state (internal)."""

    __slots__ = (
        "bad_counter_values",
        "counter_errors",
        "crc_errors",
        "dlc_errors",
        "error_count",
        "frames_ok",
        "latest",
        "latest_time_s",
        "name",
        "range_errors",
        "ref_counter",
        "rejected_while_invalid",
        "stale_bit",
        "timeout_s",
        "valid",
    )

    def __init__(self, name: str, timeout_s: float, stale_bit: int) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.stale_bit = stale_bit
        self.clear()

    def clear(self) -> None:
        self.ref_counter: int | None = None
        self.error_count = 0
        self.valid = True
        self.latest: Message | None = None
        self.latest_time_s: float | None = None
        self.frames_ok = self.crc_errors = self.counter_errors = self.bad_counter_values = 0
        self.dlc_errors = self.range_errors = self.rejected_while_invalid = 0

    def error(self) -> None:
        if self.error_count < icd.MAX_ERROR_COUNT:
            self.error_count += 1
        if self.error_count >= icd.INVALID_AT_ERRORS:
            self.valid = False

    def stale(self, now_s: float, start_s: float | None) -> bool:
        """Stale at ``now_s``; a message never received is aged from ``start_s`` (the
        first cycle; None: no cycle yet, stale)."""
        t = self.latest_time_s
        if t is None:
            t = start_s
        return t is None or not now_s - t < self.timeout_s - _TOLERANCE_S  # NaN: stale


class RxMonitor:
    """Receiver bookkeeping; see the module docstring. Time is passed in, never read."""

    def __init__(
        self,
        db: AebDatabase,
        radar_period_s: float = 0.002,
        own_tx_ids: Iterable[int] = icd.AEBD_TX_IDS,
        impersonation_hold_s: float = 1.0,
    ) -> None:
        for name, value in (
            ("radar_period_s", radar_period_s),
            ("impersonation_hold_s", impersonation_hold_s),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise CodecError(f"{name} = {value!r}: must be a finite number > 0")
        self._db = db
        self._own_tx = frozenset(own_tx_ids)
        self._hold_s = float(impersonation_hold_s)
        periods = dict(icd.PERIODS_S, RADAR_LEAD=float(radar_period_s))
        self._tracks: dict[int, _Track] = {}
        for frame_id, table in db.by_id.items():
            if table.e2e and frame_id not in self._own_tx:
                timeout_s = min(icd.STALE_PERIODS * periods[table.name], icd.STALE_CAP_S)
                track = _Track(table.name, timeout_s, icd.STALE_BITS.get(table.name, 0))
                self._tracks[frame_id] = track
        self._by_class: dict[type, _Track] = {db.by_id[i].cls: t for i, t in self._tracks.items()}
        self._stale_tracks = tuple(t for t in self._tracks.values() if t.stale_bit)
        self._last_impersonation_s: float | None = None
        self._impersonation_frames = 0
        self._unknown_frames = 0
        self._out_of_range: str | None = None
        self._start_s: float | None = None  # the first fault_flags query (the first cycle)

    def timeout_s(self, cls: type[Message]) -> float:
        """How long ``cls`` may go without an accepted frame before it is stale."""
        return self._track(cls).timeout_s

    def on_frame(self, arbitration_id: object, data: object, now_s: float) -> DecodeResult:
        """Check one received frame and do the bookkeeping. Never raises (``object``
        arguments: see :func:`aebd.codec.decode`)."""
        if not isinstance(arbitration_id, int):
            return self._other(arbitration_id, data, now_s)
        track = self._tracks.get(arbitration_id)
        if track is None:
            return self._other(arbitration_id, data, now_s)
        table = self._db.by_id[arbitration_id]
        if type(data) is not bytes:
            data = bytes(data) if isinstance(data, bytearray | memoryview) else b""
        if len(data) != table.dlc:
            track.dlc_errors += 1
            track.error()
            return decode(self._db, arbitration_id, data)
        res = decode_table(table, data)
        status = res.status
        if status is _OK or status is _OUT_OF_RANGE:
            # the CRC was good, so its counter was really sent (also when a value is out
            # of range): check it and move the reference
            ref = track.ref_counter
            track.ref_counter = res.counter
            if ref is not None and (res.counter - ref) % icd.COUNTER_MODULO != 1:  # type: ignore[operator]
                track.counter_errors += 1
                track.error()
                return DecodeResult(
                    DecodeStatus.COUNTER_ERROR,
                    None,
                    res.counter,
                    f"{table.name}: COUNTER {res.counter} after {ref}",
                )
            if status is _OUT_OF_RANGE:
                track.range_errors += 1
                self._out_of_range = res.detail.partition(":")[0]
                return res
            if track.error_count:
                track.error_count -= 1
                if track.error_count == 0:
                    track.valid = True
            if not track.valid:
                track.rejected_while_invalid += 1
                return DecodeResult(
                    DecodeStatus.MESSAGE_INVALID,
                    None,
                    res.counter,
                    f"{table.name}: invalid, error count {track.error_count}",
                )
            track.frames_ok += 1
            track.latest = res.message
            track.latest_time_s = now_s
            return res
        if status is DecodeStatus.BAD_CRC:
            track.crc_errors += 1
        else:  # BAD_COUNTER_VALUE
            track.counter_errors += 1
            track.bad_counter_values += 1
        track.error()
        return res

    def _other(self, arbitration_id: object, data: object, now_s: float) -> DecodeResult:
        if isinstance(arbitration_id, int) and arbitration_id in self._own_tx:
            self._impersonation_frames += 1
            self._last_impersonation_s = now_s
            return DecodeResult(
                DecodeStatus.IMPERSONATION,
                None,
                None,
                f"frame with our own id {arbitration_id:#x} that we did not send",
            )
        res = decode(self._db, arbitration_id, data)
        if res.status is DecodeStatus.UNKNOWN_ID:
            self._unknown_frames += 1
        return res

    def latest(self, cls: type[M]) -> M | None:
        """Latest accepted values of ``cls`` (None before the first)."""
        return self._track(cls).latest  # type: ignore[return-value]

    def latest_time_s(self, cls: type[Message]) -> float | None:
        """``now_s`` of the frame behind :meth:`latest`."""
        return self._track(cls).latest_time_s

    def is_stale(self, cls: type[Message], now_s: float) -> bool:
        return self._track(cls).stale(now_s, self._start_s)

    def is_valid(self, cls: type[Message]) -> bool:
        """False from five errors until the error count is back at zero."""
        return self._track(cls).valid

    def impersonation(self, now_s: float) -> bool:
        t = self._last_impersonation_s
        return t is not None and not now_s - t >= self._hold_s  # NaN: flagged

    def fault_flags(self, now_s: float) -> int:
        """FaultFlags bits 0-4 (stale), 5 (any monitored message invalid), 7 (impersonation).

        Bit 6 (implausible) is the runtime's plausibility check; see ``stats()`` for
        out-of-range counts. The first query (with a finite ``now_s``) is the start of the
        ICD's start-up window: a message not yet received is not stale before its timeout.
        """
        start = self._start_s
        if start is None and math.isfinite(now_s):
            start = self._start_s = now_s
        flags = 0
        for track in self._stale_tracks:
            if track.stale(now_s, start):
                flags |= track.stale_bit
        for track in self._tracks.values():
            if not track.valid:
                flags |= MESSAGE_INVALID_BIT
                break
        if self.impersonation(now_s):
            flags |= IMPERSONATION_BIT
        return flags

    def pop_out_of_range(self) -> str | None:
        """``MESSAGE.SIGNAL`` of the latest CRC-valid frame with a value out of range since
        the last call (None: none), then forget it."""
        name = self._out_of_range
        self._out_of_range = None
        return name

    def stats(self) -> RxStats:
        return RxStats(
            messages=tuple(
                MessageStats(
                    name=t.name,
                    frames_ok=t.frames_ok,
                    crc_errors=t.crc_errors,
                    counter_errors=t.counter_errors,
                    bad_counter_values=t.bad_counter_values,
                    dlc_errors=t.dlc_errors,
                    range_errors=t.range_errors,
                    rejected_while_invalid=t.rejected_while_invalid,
                    error_count=t.error_count,
                    valid=t.valid,
                )
                for t in self._tracks.values()
            ),
            unknown_frames=self._unknown_frames,
            impersonation_frames=self._impersonation_frames,
        )

    def reset(self) -> None:
        """Forget everything received (no counter references; the next query starts a
        new start-up window, as for a new run)."""
        for track in self._tracks.values():
            track.clear()
        self._start_s = None
        self._last_impersonation_s = None
        self._impersonation_frames = 0
        self._unknown_frames = 0
        self._out_of_range = None

    def _track(self, cls: type) -> _Track:
        track = self._by_class.get(cls)
        if track is None:
            raise KeyError(f"{cls.__name__} is not monitored here")
        return track
