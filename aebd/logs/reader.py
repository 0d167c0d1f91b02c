"""Streaming log reading with line numbers for bad lines.

candump -L text (``.log``, ``.log.gz``) is parsed here, line by line, so that a bad line is
reported as ``file:line: reason`` and skipped; ``.asc`` and ``.blf`` go through python-can's
readers (which stop at the first frame they cannot parse: that is reported, and reading ends
there). Nothing is loaded whole: memory stays flat however long the file.

Skipped, and counted in :attr:`LogReader.skipped` (the first few in :attr:`LogReader.issues`):
malformed or over-long lines, remote, error and CAN FD frames, payloads over 8 bytes, and
frames out of time order (a frame older than the one before it, or a single frame stamped
ahead of both its neighbours).
"""

from __future__ import annotations

import gzip
import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Final, TextIO

import can

from aebd.logs.errors import LogError
from aebd.logs.writer import log_format

#: Suffixes :func:`open_log` reads (``.gz`` looked through for the text formats).
READ_SUFFIXES: Final[tuple[str, ...]] = (".log", ".asc", ".blf")

MAX_LINE_CHARS: Final = 4096
_CAN_ERR_FLAG: Final = 0x20000000
_FROMHEX: Final = bytes.fromhex  # looked up once (compiled, a method lookup per line costs)


@dataclass(frozen=True, slots=True, init=False)
class LogFrame:
    """One frame of a log. ``line`` is the 1-based line (frame index for .blf);
    ``is_rx`` the direction when the file stores one (python-can's `` R``/`` T``), else None.

    A log has millions of these: the explicit ``__init__`` (``init=False``) is what makes
    them cheap when mypyc compiles this module (docs/performance.md).
    """

    t_s: float
    arbitration_id: int
    data: bytes
    line: int
    is_rx: bool | None

    def __init__(
        self, t_s: float, arbitration_id: int, data: bytes, line: int, is_rx: bool | None
    ) -> None:
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "arbitration_id", arbitration_id)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "line", line)
        object.__setattr__(self, "is_rx", is_rx)


def parse_candump_line(text: str, line: int = 0) -> LogFrame | str | None:
    """Parse one candump -L line (number ``line``): the frame, the reason it is unusable, or
    None for a blank line."""
    parts = text.split()
    if len(parts) == 4:
        flag = parts[3]
        if flag == "R" or flag == "r":
            is_rx: bool | None = True
        elif flag == "T" or flag == "t":
            is_rx = False
        else:
            return f"unexpected field {flag[:20]!r} after the frame"
    elif len(parts) == 3:
        is_rx = None
    elif not parts:
        return None
    else:
        return "not a candump -L line '(TIME) IFACE ID#DATA'"
    stamp = parts[0]
    if len(stamp) < 3 or stamp[0] != "(" or stamp[-1] != ")":
        return f"bad timestamp {stamp[:30]!r}"
    try:
        t_s = float(stamp[1:-1])
    except ValueError:
        return f"bad timestamp {stamp[:30]!r}"
    if not math.isfinite(t_s):
        return f"bad timestamp {stamp[:30]!r}"
    id_text, sep, data_text = parts[2].partition("#")
    if not sep:
        return f"bad frame {parts[2][:30]!r}: no '#'"
    if len(id_text) not in (3, 8):
        return f"bad identifier {id_text[:12]!r}: 3 (standard) or 8 (extended) hex digits"
    try:
        can_id = int(id_text, 16)
    except ValueError:
        return f"bad identifier {id_text[:12]!r}"
    if len(id_text) == 8 and can_id & _CAN_ERR_FLAG:
        return "error frame"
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
    return LogFrame(t_s, can_id & 0x1FFFFFFF, data, line, is_rx)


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
            return self._ordered(self._candump())
        return self._ordered(self._python_can())

    def _ordered(self, frames: Iterable[LogFrame]) -> Iterator[LogFrame]:
        """Drop frames out of time order, with one frame of look-ahead so that a single
        frame stamped far ahead costs that frame, not every frame after it.

        For ``a <= b > c``: ``b`` is dropped if ``c >= a`` and ``b - c > c - a`` (``b`` stands
        out), else ``c`` is. The frames given out never go backwards."""
        last_t_s = -math.inf  # the last frame given out
        held: LogFrame | None = None  # the newest frame, not yet given out
        for frame in frames:
            if held is None:
                if frame.t_s < last_t_s:
                    self._backwards(frame, last_t_s)
                else:
                    held = frame
                continue
            if frame.t_s >= held.t_s:
                self.frames += 1
                yield held
                last_t_s, held = held.t_s, frame
            elif frame.t_s >= last_t_s and (
                held.t_s - frame.t_s > frame.t_s - last_t_s or last_t_s == -math.inf
            ):
                # ``held`` is further ahead of ``frame`` than ``frame`` is of the frame
                # before: ``held`` jumped ahead (else ``frame`` went backwards)
                self.note(
                    held.line,
                    f"timestamp jumps ahead ({held.t_s:.6f}, next frame "
                    f"{frame.t_s:.6f}); frame skipped",
                )
                held = frame
            else:
                self._backwards(frame, held.t_s)
        if held is not None:
            self.frames += 1
            yield held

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
        readline = file.readline  # with a limit: a line with no end is not read whole
        with file:
            try:
                while line := readline(MAX_LINE_CHARS):
                    number += 1
                    if len(line) == MAX_LINE_CHARS and not line.endswith("\n"):
                        while (rest := readline(MAX_LINE_CHARS)) and not rest.endswith("\n"):
                            pass
                        self.note(number, f"line longer than {MAX_LINE_CHARS} characters")
                        continue
                    parsed = parse_candump_line(line, number)
                    if isinstance(parsed, LogFrame):
                        yield parsed
                    elif parsed is not None:
                        self.note(number, parsed)
            except (EOFError, gzip.BadGzipFile) as exc:
                self.stopped_early = f"{self.path}:{number + 1}: unreadable from here: {exc}"
            except OSError as exc:
                raise LogError(
                    f"{self.path}:{number + 1}: read error: {exc.strerror or exc}"
                ) from None
            finally:
                self.lines = number

    def _python_can(self) -> Iterator[LogFrame]:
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
                )
        except Exception as exc:  # python-can readers raise anything on junk
            self.stopped_early = (
                f"{self.path}: frame {index + 1}: unreadable from here: {type(exc).__name__}: {exc}"
            )
        finally:
            self.lines = index
            reader.stop()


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
