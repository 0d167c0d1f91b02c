"""Streaming log reading with line numbers for bad lines.

candump -L text (``.log``, ``.log.gz``) is parsed here, line by line, so that a bad line is
reported as ``file:line: reason`` and skipped; ``.asc`` and ``.blf`` go through python-can's
readers (which stop at the first frame they cannot parse: that is reported, and reading ends
there). Nothing is loaded whole: memory stays flat however long the file.

Skipped, and counted in :attr:`LogReader.skipped` (the first few in :attr:`LogReader.issues`):
malformed or over-long lines, remote, error and CAN FD frames, payloads over 8 bytes, and
frames out of time order on their channel (a frame older than the one before it, or a
single frame stamped ahead of both its neighbours). Frames of different channels are put
back in time order (a merge of per-bus captures is out of order across buses by a few
milliseconds), within :data:`CHANNEL_SKEW_S`.
"""

from __future__ import annotations

import gc
import gzip
import math
import sys
from collections import Counter, deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, TextIO

import can

from aebd.logs.errors import LogError
from aebd.logs.writer import log_format, mf4_missing
from aebd.physics.numeric import finite

#: Suffixes :func:`open_log` reads (``.gz`` looked through for the text formats).
READ_SUFFIXES: Final[tuple[str, ...]] = (".log", ".asc", ".blf", ".mf4")

MAX_LINE_CHARS: Final = 4096
#: The text is read in blocks of this many characters, split into lines.
READ_BLOCK_CHARS: Final = 1 << 14
_CAN_ERR_FLAG: Final = 0x20000000
_FROMHEX: Final = bytes.fromhex  # looked up once (compiled, a method lookup per line costs)
#: Frames of different channels may be out of time order by this much (s): they are put
#: back in order; a frame later still is skipped.
CHANNEL_SKEW_S: Final = 0.1


@dataclass(frozen=True, slots=True, init=False)
class LogFrame:
    """One frame of a log. ``line`` is the 1-based line (frame index for .blf);
    ``is_rx`` the direction when the file stores one (python-can's `` R``/`` T``), else None;
    ``channel`` the interface the frame was seen on (candump's ``can0``, ``can1``, ...; the
    channel of an .asc/.blf message), ``""`` where the file names none.

    A log has millions of these: the explicit ``__init__`` (``init=False``) is what makes
    them cheap when mypyc compiles this module (docs/performance.md).
    """

    t_s: float
    arbitration_id: int
    data: bytes
    line: int
    is_rx: bool | None
    channel: str = ""

    def __init__(
        self,
        t_s: float,
        arbitration_id: int,
        data: bytes,
        line: int,
        is_rx: bool | None,
        channel: str = "",
    ) -> None:
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "arbitration_id", arbitration_id)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "line", line)
        object.__setattr__(self, "is_rx", is_rx)
        object.__setattr__(self, "channel", channel)


def parse_candump_line(text: str, line: int = 0) -> LogFrame | str | None:
    """Parse one candump -L line (number ``line``): the frame, the reason it is unusable, or
    None for a blank line."""
    return CandumpParser().parse(text, line)


#: At most this many distinct identifier texts are remembered (memory stays flat).
MAX_CACHED_IDS: Final = 4096


class CandumpParser:
    """:func:`parse_candump_line` with two caches for long logs: the last timestamp (the
    frames of one lockstep tick, or of one capture burst, share it) and the identifiers
    already seen (a bus has a few). Same results as the function, line for line."""

    def __init__(self) -> None:
        self._stamp = ""
        self._stamp_s = 0.0
        self._ids: dict[str, int] = {}

    def parse(self, text: str, line: int) -> LogFrame | str | None:
        parts = text.split()
        n = len(parts)
        if n == 4:
            flag = parts[3]
            if flag == "R" or flag == "r":
                is_rx: bool | None = True
            elif flag == "T" or flag == "t":
                is_rx = False
            else:
                return f"unexpected field {flag[:20]!r} after the frame"
        elif n == 3:
            is_rx = None
        elif n == 0:
            return None
        else:
            return "not a candump -L line '(TIME) IFACE ID#DATA'"
        stamp = parts[0]
        if stamp == self._stamp:
            t_s = self._stamp_s
        else:
            if len(stamp) < 3 or stamp[0] != "(" or stamp[-1] != ")":
                return f"bad timestamp {stamp[:30]!r}"
            try:
                t_s = float(stamp[1:-1])
            except ValueError:
                return f"bad timestamp {stamp[:30]!r}"
            if not finite(t_s):
                return f"bad timestamp {stamp[:30]!r}"
            self._stamp, self._stamp_s = stamp, t_s
        frame = parts[2]
        size = len(frame)
        if size > 3 and frame[3] == "#":
            id_text, data_text = frame[:3], frame[4:]
        elif size > 8 and frame[8] == "#":
            id_text, data_text = frame[:8], frame[9:]
        else:
            id_text, sep, data_text = frame.partition("#")
            if not sep:
                return f"bad frame {frame[:30]!r}: no '#'"
        can_id = self._ids.get(id_text)
        if can_id is None:
            parsed = _identifier(id_text)
            if isinstance(parsed, str):
                return parsed
            can_id = parsed
            if len(self._ids) < MAX_CACHED_IDS:
                self._ids[id_text] = can_id
        first = data_text[0] if data_text else ""
        if first == "R" or first == "r":
            return "remote frame"
        if first == "#":
            return "CAN FD frame (not supported)"
        if len(data_text) % 2:
            return f"truncated payload {data_text[:20]!r} (odd number of hex digits)"
        if len(data_text) > 16:
            return f"payload of {len(data_text) // 2} bytes (classic CAN has at most 8)"
        try:
            data = _FROMHEX(data_text)
        except ValueError:
            return f"bad payload {data_text[:20]!r}"
        return LogFrame(t_s, can_id, data, line, is_rx, parts[1])


def _identifier(id_text: str) -> int | str:
    """The 29-bit identifier of a candump id text, or why it is unusable."""
    if len(id_text) not in (3, 8):
        return f"bad identifier {id_text[:12]!r}: 3 (standard) or 8 (extended) hex digits"
    try:
        can_id = int(id_text, 16)
    except ValueError:
        return f"bad identifier {id_text[:12]!r}"
    if len(id_text) == 8 and can_id & _CAN_ERR_FLAG:
        return "error frame"
    return can_id & 0x1FFFFFFF


class LogReader:
    """An iterable of :class:`LogFrame` over one file; iterate once. See the module doc."""

    def __init__(self, path: Path, max_reported: int = 5, text: TextIO | None = None) -> None:
        """``text``: read candump -L lines from this stream instead of opening ``path``
        (which then only names the source in messages)."""
        self.path = Path(path)
        self._text = text
        self.format = ".log" if text is not None else log_format(self.path)
        self.max_reported = max_reported
        self.issues: list[str] = []
        self.skipped = 0
        self.skipped_by_reason: Counter[str] = Counter()
        self.lines = 0
        self.frames = 0
        self.stopped_early: str | None = None

    def note(self, where: int | None, reason: str) -> None:
        """Count one skipped line/frame and keep the first few as ``file:line: reason``."""
        self.skipped += 1
        self.skipped_by_reason[reason.split(" (")[0].split(" '")[0].split(" {")[0]] += 1
        if len(self.issues) < self.max_reported:
            loc = f"{self.path}:{where}" if where is not None else str(self.path)
            self.issues.append(f"{loc}: {reason}")

    def __iter__(self) -> Iterator[LogFrame]:
        if self.format == ".log":
            return self._merged(self._ordered(self._candump()))
        return self._merged(self._ordered(self._python_can()))

    def _ordered(self, frames: Iterable[LogFrame]) -> Iterator[LogFrame]:
        """Drop frames out of time order within their channel, with one frame of look-ahead
        per channel so that a single frame stamped far ahead costs that frame, not every
        frame after it.

        For ``a <= b > c`` on one channel: ``b`` is dropped if ``c >= a`` and
        ``b - c > c - a`` (``b`` stands out), else ``c`` is. Each channel's frames given out
        never go backwards; :meth:`_merged` puts the channels together."""
        last: dict[str, float] = {}  # per channel, the last frame given out
        held: dict[str, LogFrame | None] = {}  # per channel, the newest frame not given out
        ch = ""  # the channel of the frame before (its state in the locals below)
        last_t_s = -math.inf
        h: LogFrame | None = None
        for frame in frames:
            if frame.channel != ch:  # another channel: swap its state in
                last[ch], held[ch] = last_t_s, h
                ch = frame.channel
                last_t_s, h = last.get(ch, -math.inf), held.get(ch)
            if h is None:
                if frame.t_s < last_t_s:
                    self._backwards(frame, last_t_s)
                else:
                    h = frame
                continue
            if frame.t_s >= h.t_s:
                yield h
                last_t_s, h = h.t_s, frame
            elif frame.t_s >= last_t_s and (
                h.t_s - frame.t_s > frame.t_s - last_t_s or last_t_s == -math.inf
            ):
                # ``h`` is further ahead of ``frame`` than ``frame`` is of the frame
                # before: ``h`` jumped ahead (else ``frame`` went backwards)
                self.note(
                    h.line,
                    f"timestamp jumps ahead ({h.t_s:.6f}, next frame "
                    f"{frame.t_s:.6f}); frame skipped",
                )
                h = frame
            else:
                self._backwards(frame, h.t_s)
        held[ch] = h
        yield from sorted((f for f in held.values() if f is not None), key=_time_and_line)

    def _merged(self, frames: Iterable[LogFrame]) -> Iterator[LogFrame]:
        """The frames in time order across channels, ties in file order.

        A merge of per-bus captures is out of order across buses by a few milliseconds
        (22 ms in the Kona EV log). So, while a log has shown one channel only, its frames
        pass straight through (after the first :data:`CHANNEL_SKEW_S`, held to see whether
        another channel starts with older frames); from the moment it has several, each
        frame is held for :data:`CHANNEL_SKEW_S` and given out oldest first. A frame later
        than that is dropped and reported."""
        held: deque[LogFrame] = deque()  # in time order, ties in file order
        merging = False
        probing = True  # the first CHANNEL_SKEW_S of the log: held, channels counted
        first_channel: str | None = None
        out_t_s = -math.inf
        for frame in frames:
            t_s = frame.t_s
            if not merging:
                if first_channel is None:
                    first_channel = frame.channel
                if frame.channel == first_channel:
                    if not probing:
                        self.frames += 1
                        out_t_s = t_s
                        yield frame
                        continue
                    held.append(frame)  # one channel, in order already (see _ordered)
                    if t_s - held[0].t_s <= CHANNEL_SKEW_S:
                        continue
                    probing = False  # one channel for the whole first window
                    while held:
                        out = held.popleft()
                        self.frames += 1
                        out_t_s = out.t_s
                        yield out
                    continue
                merging = True  # a second channel: from now on, merge
            if t_s < out_t_s:
                self.note(
                    frame.line,
                    f"timestamp more than {CHANNEL_SKEW_S} s behind another channel's "
                    f"({t_s:.6f} after {out_t_s:.6f}); frame skipped",
                )
                continue
            if not held or t_s >= held[-1].t_s:
                held.append(frame)  # the common case: in order
            else:  # older than the newest held: into its place, after equal times
                i = len(held) - 1
                while i > 0 and held[i - 1].t_s > t_s:
                    i -= 1
                held.insert(i, frame)
            cutoff_s = t_s - CHANNEL_SKEW_S
            while held and held[0].t_s <= cutoff_s:
                out = held.popleft()
                out_t_s = out.t_s
                self.frames += 1
                yield out
        while held:
            self.frames += 1
            yield held.popleft()

    def _backwards(self, frame: LogFrame, after_s: float) -> None:
        self.note(
            frame.line,
            f"timestamp goes backwards ({frame.t_s:.6f} after {after_s:.6f}); frame skipped",
        )

    def _open_text(self) -> TextIO:
        if self.path.suffix.lower() == ".gz":
            return gzip.open(self.path, "rt", encoding="utf-8", errors="replace")
        return open(self.path, encoding="utf-8", errors="replace")

    def _candump(self) -> Iterator[LogFrame]:
        try:
            file = self._text if self._text is not None else self._open_text()
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read: {exc.strerror or exc}") from None
        number = 0
        parser = CandumpParser()  # called directly: a compiled call, not a bound method
        rest = ""  # the unfinished last line of the previous block
        too_long = False  # inside a line already reported as too long
        with file:
            try:
                while True:
                    block = file.read(
                        READ_BLOCK_CHARS
                    )  # blocks: a line with no end is not read whole
                    lines = (rest + block).split("\n") if block else [rest]
                    rest = lines.pop() if block else ""
                    for text in lines:
                        if too_long:  # the end of a line reported already
                            too_long = False
                            continue
                        if not text and not block:
                            continue  # no unfinished last line
                        number += 1
                        if len(text) >= MAX_LINE_CHARS:
                            self.note(number, f"line longer than {MAX_LINE_CHARS} characters")
                            continue
                        parsed = parser.parse(text, number)
                        if isinstance(parsed, LogFrame):
                            yield parsed
                        elif parsed is not None:
                            self.note(number, parsed)
                    if len(rest) >= MAX_LINE_CHARS and not too_long:
                        number += 1
                        self.note(number, f"line longer than {MAX_LINE_CHARS} characters")
                        too_long, rest = True, ""
                    elif too_long:
                        rest = ""
                    if not block:
                        break
            except (EOFError, gzip.BadGzipFile) as exc:
                self.stopped_early = f"{self.path}:{number + 1}: unreadable from here: {exc}"
            except OSError as exc:
                raise LogError(
                    f"{self.path}:{number + 1}: read error: {exc.strerror or exc}"
                ) from None
            finally:
                self.lines = number

    def _python_can(self) -> Iterator[LogFrame]:
        if self.format == ".mf4":
            reader, problem = _open_mf4(self.path)
            if reader is None:  # as a candump file of no frame: the same one-line error
                self.note(None, f"not a readable MDF4 file ({problem})")
                return
        else:
            try:
                reader = can.LogReader(self.path)
            except Exception as exc:  # python-can's readers raise anything on a bad header
                raise LogError(f"{self.path}: cannot read: {type(exc).__name__}: {exc}") from None
        index = 0
        try:
            for msg in reader:
                index += 1
                if msg.is_error_frame or msg.is_remote_frame or msg.is_fd or msg.dlc > 8:
                    self.note(index, "error, remote or CAN FD frame")
                    continue
                yield LogFrame(
                    float(msg.timestamp),
                    int(msg.arbitration_id),
                    bytes(msg.data),
                    index,
                    bool(msg.is_rx),
                    "" if msg.channel is None else str(msg.channel),
                )
        except Exception as exc:  # python-can readers raise anything on junk
            self.stopped_early = (
                f"{self.path}: frame {index + 1}: unreadable from here: {type(exc).__name__}: {exc}"
            )
        finally:
            self.lines = index
            reader.stop()


def _quiet(unraisable: Any) -> None:
    """An unraisable-exception hook that says nothing (see :func:`_open_mf4`)."""


def _open_mf4(path: Path) -> tuple[Any, str]:
    """python-can's MF4 reader (asammdf) for ``path``, or None and why not. A malformed
    file leaves asammdf's half-made reader to complain from its ``__del__`` (a traceback
    on stderr): that one is silenced here."""
    missing = mf4_missing(path)
    if missing:
        raise LogError(missing)
    hook = sys.unraisablehook
    sys.unraisablehook = _quiet
    try:
        try:
            return can.LogReader(path), ""
        except Exception as exc:  # asammdf raises anything on junk
            problem = f"{type(exc).__name__}: {exc}".splitlines()[0]
        gc.collect()  # the half-made reader goes now, under the quiet hook
        return None, problem
    finally:
        sys.unraisablehook = hook


def open_log(path: Path, max_reported: int = 5) -> LogReader:
    """A reader for ``path``; :class:`LogError` (one line) if it cannot be used at all."""
    path = Path(path)
    fmt = log_format(path)
    if fmt not in READ_SUFFIXES:
        raise LogError(
            f"{path}: unknown log format {fmt or '(no suffix)'!r} "
            f"(readable: {', '.join(READ_SUFFIXES)}, .log.gz, .asc.gz)"
        )
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if not path.is_file():
        raise LogError(f"{path}: not a regular file")
    try:
        with open(path, "rb") as probe:
            first = probe.read(1)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not first:
        raise LogError(f"{path}: empty file")
    return LogReader(path, max_reported)


def _time_and_line(frame: LogFrame) -> tuple[float, int]:
    return (frame.t_s, frame.line)
