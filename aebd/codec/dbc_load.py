"""Loading real cars' DBC files as published, saying what had to be worked around.

opendbc's files do not all load with cantools as they are. :func:`load_dbc` copes with the
known quirks in memory (the file is never changed) and reports each one once, as a
:class:`DbcWarning` naming the file, the line and what was done:

- a malformed ``CM_`` comment statement (e.g. ``CM_ 145 "..."``, a comment with neither
  ``BU_``/``BO_``/``SG_``/``EV_`` nor a plain string form; ``CM_ SG_ 304 "..."`` without a
  signal name) is blanked before parsing, keeping the line numbers: the comment is lost,
  nothing else;
- a message id above 0x7FF written without the DBC's extended-frame flag (bit 31), as
  opendbc writes Honda's 29-bit ids, is taken as a 29-bit extended id (the flag is added in
  memory), as opendbc's own parser does;
- signals that overlap within a message (dashboard messages such as Toyota PCS_HUD, VW
  PLA_01) make cantools refuse the file when strict; it is then loaded non-strict and every
  overlapping pair is reported by message and signals: decoding either of them may give
  garbage, the rest of the file is unaffected.

A file that cannot be read or parsed even so raises :class:`DbcLoadError`, one line naming
the file and the reason (no traceback reaches the user).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any, Final, TypeVar

import cantools

from .errors import CodecError

#: A well-formed comment statement (cantools' DBC grammar), possibly over several lines.
_CM_OK: Final = re.compile(
    r'CM_\s+(?:(?:BU_|EV_)\s+\w+\s+|BO_\s+\d+\s+|SG_\s+\d+\s+\w+\s+)?"(?:\\.|[^"\\])*"\s*;\s*',
    re.DOTALL,
)
_BO: Final = re.compile(r"^BO_\s+(\d+)\s+(\w+)\s*:", re.MULTILINE)
_EXTENDED_FLAG: Final = 0x8000_0000
_SNIPPET: Final = 60


class DbcLoadError(CodecError):
    """A DBC that cannot be used at all; the message is one line naming the file."""


@dataclass(frozen=True, slots=True)
class DbcWarning:
    """One quirk worked around: ``FILE:LINE: what`` (``FILE: what`` without a line)."""

    path: Path
    line: int | None
    what: str

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line is not None else str(self.path)
        return f"{where}: {self.what}"


@dataclass(frozen=True, slots=True)
class LoadedDbc:
    """A cantools database (``db``) and the quirks met on the way."""

    path: Path
    db: Any  # cantools.database.can.Database
    warnings: tuple[DbcWarning, ...]
    strict: bool  # False: loaded non-strict (overlapping signals)


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _snippet(text: str) -> str:
    text = _one_line(text)
    return text if len(text) <= _SNIPPET else text[: _SNIPPET - 3] + "..."


def _statement_end(lines: list[str], first: int) -> int:
    """Index of the last line of the statement starting at ``lines[first]`` (a CM_ whose
    string runs over several lines ends at the line where its quotes balance)."""
    quotes = 0
    for i in range(first, len(lines)):
        quotes += len(re.findall(r'(?<!\\)"', lines[i]))
        if quotes % 2 == 0 and quotes:
            return i
    return first


def _blank_bad_comments(path: Path, lines: list[str], warnings: list[DbcWarning]) -> None:
    i = 0
    while i < len(lines):
        if lines[i].startswith("CM_"):
            end = _statement_end(lines, i)
            statement = "\n".join(lines[i : end + 1])
            if _CM_OK.fullmatch(statement) is None:
                warnings.append(
                    DbcWarning(path, i + 1, f"skipped malformed comment: {_snippet(statement)}")
                )
                for j in range(i, end + 1):
                    lines[j] = ""
            i = end + 1
        else:
            i += 1


def _flag_long_standard_ids(path: Path, lines: list[str], warnings: list[DbcWarning]) -> None:
    for i, text in enumerate(lines):
        m = _BO.match(text)
        if m is None:
            continue
        frame_id = int(m.group(1))
        if 0x7FF < frame_id < _EXTENDED_FLAG:
            warnings.append(
                DbcWarning(
                    path,
                    i + 1,
                    f"message {m.group(2)} id {frame_id:#x} is above 0x7FF without the "
                    "extended flag: taken as a 29-bit extended id",
                )
            )
            lines[i] = text[: m.start(1)] + str(frame_id | _EXTENDED_FLAG) + text[m.end(1) :]


def signal_bits(sig: Any) -> frozenset[int]:
    """The payload bit positions (byte * 8 + bit in byte) of a cantools signal."""
    bits: set[int] = set()
    pos = int(sig.start)
    for _ in range(int(sig.length)):
        bits.add(pos)
        if sig.byte_order == "little_endian":
            pos += 1
        else:  # Motorola: towards the MSB of the next byte after bit 0 of this one
            pos = pos + 15 if pos % 8 == 0 else pos - 1
    return frozenset(bits)


def _may_coexist(a: Any, b: Any) -> bool:
    """Whether two signals can be in the same frame (not two branches of a multiplexer)."""
    ia, ib = a.multiplexer_ids, b.multiplexer_ids
    if not ia or not ib:
        return True
    return bool(set(ia) & set(ib))


def overlaps(db: Any) -> list[tuple[Any, str, str]]:
    """(message, signal, signal) for every pair of signals sharing a bit in one frame."""
    found = []
    for msg in db.messages:
        bits = [(s, signal_bits(s)) for s in msg.signals]
        for (a, ba), (b, bb) in combinations(bits, 2):
            if ba & bb and _may_coexist(a, b):
                found.append((msg, a.name, b.name))
    return found


def _bo_lines(lines: list[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for i, text in enumerate(lines):
        m = _BO.match(text)
        if m is not None:
            out.setdefault(m.group(2), i + 1)
    return out


def _parse(text: str, strict: bool) -> Any:
    return cantools.database.load_string(text, database_format="dbc", strict=strict)


#: Parsed DBCs by (path, content): a process that sets up several loops on the same car
#: (a replay, a campaign's runs, hil_sim beside aebd in one process) parses each file once.
#: Keyed on the bytes, so an edited file is parsed again; the databases are only read.
_PARSED: dict[tuple[str, bytes], LoadedDbc] = {}
_T = TypeVar("_T")
MAX_PARSED: Final = 8


def load_dbc(path: str | Path) -> LoadedDbc:
    """Load a DBC as published; see the module docstring. :class:`DbcLoadError` if unusable.

    The same file with the same content gives the same :class:`LoadedDbc` (parsed once)."""
    return parsed_once(_PARSED, Path(path), _load, DbcLoadError)


def parsed_once(
    cache: dict[tuple[str, bytes], _T],
    path: Path,
    parse: Callable[[Path, bytes], _T],
    error: type[CodecError],
) -> _T:
    """``parse(path, content)``, kept in ``cache`` by (path, content): the same file with the
    same bytes is parsed once, an edited one again; the oldest entry is dropped beyond
    :data:`MAX_PARSED`. A file that cannot be read is ``error``, in one line."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise error(f"{path}: cannot read DBC: {err.strerror or err}") from None
    key = (str(path), raw)
    value = cache.get(key)
    if value is None:
        if len(cache) >= MAX_PARSED:
            del cache[next(iter(cache))]
        value = cache[key] = parse(path, raw)
    return value


def _load(path: Path, raw: bytes) -> LoadedDbc:
    warnings: list[DbcWarning] = []
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        text = raw.decode("cp1252", errors="replace")
        line = raw[: err.start].count(b"\n") + 1
        warnings.append(DbcWarning(path, line, "not UTF-8: read as cp1252 (cantools' default)"))
    lines = text.splitlines()
    _blank_bad_comments(path, lines, warnings)
    _flag_long_standard_ids(path, lines, warnings)
    mended = "\n".join(lines) + "\n"
    try:
        return LoadedDbc(path, _parse(mended, strict=True), tuple(warnings), strict=True)
    except Exception as strict_err:  # cantools raises many types; see below
        strict_reason = _one_line(str(strict_err)) or type(strict_err).__name__
    try:
        db = _parse(mended, strict=False)
    except Exception as err:
        reason = _one_line(str(err)) or type(err).__name__
        raise DbcLoadError(f"{path}: cannot parse DBC: {reason}") from None
    if not db.messages:
        raise DbcLoadError(f"{path}: cannot parse DBC: no messages ({strict_reason})")
    at = _bo_lines(lines)
    found = len(warnings)
    for msg, a, b in overlaps(db):
        warnings.append(
            DbcWarning(
                path,
                at.get(msg.name),
                f"message {msg.name}: signals {a} and {b} overlap (loaded non-strict; "
                "decoding them may give garbage)",
            )
        )
    for msg in db.messages:
        for sig in msg.signals:
            if max(signal_bits(sig)) >= 8 * msg.length:
                warnings.append(
                    DbcWarning(
                        path,
                        at.get(msg.name),
                        f"message {msg.name}: signal {sig.name} does not fit in its "
                        f"{msg.length} bytes (loaded non-strict; it cannot be decoded)",
                    )
                )
    if len(warnings) == found:
        warnings.append(DbcWarning(path, None, f"loaded non-strict: {strict_reason}"))
    return LoadedDbc(path, db, tuple(warnings), strict=False)
