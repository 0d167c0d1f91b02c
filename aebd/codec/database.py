"""Loading the DBC and turning it into integer bit tables for the fast encoder and decoder.

The DBC stays the single source of truth: at load time every signal of every ICD message is
read from the cantools database into a :class:`SignalTable` (shift, mask, sign, scale,
offset, raw range). The encoder and decoder then work on one 64-bit little-endian integer
per frame, which is what an Intel-order DBC layout is.

:func:`load_database` also checks that the DBC has what the ICD and the codec need (ids,
DLC 8, Intel order, CRC in byte 0, COUNTER in the low nibble of byte 1, ranges covering and
resolutions at least as fine as the ICD's); a DBC that fails raises one :class:`CodecError`
line naming the path and every problem.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Final, Literal

import cantools

import aebd
from aebd import icd

from .crc import id_prefix
from .dbc_load import parsed_once
from .errors import CodecError
from .messages import ALL_MESSAGES, Message, message_name, signal_names

FieldKind = Literal["bool", "int", "float"]

_EPS: Final = 1e-9


@dataclass(frozen=True, slots=True)
class SignalTable:
    """One signal as integer bit operations on the frame's little-endian 64-bit word."""

    field: str  # dataclass field name
    signal: str  # DBC signal name
    kind: FieldKind
    shift: int  # start bit (LSB) in the little-endian word
    length: int
    mask: int
    signed: bool
    scale: float
    offset: float
    raw_min: int  # DBC [min|max] as raw values (clamped to what the bits can hold)
    raw_max: int
    cap_min: int  # what the bits can hold
    cap_max: int
    wraps: bool  # the encoder reduces it modulo its range instead of clamping (ICD counts)


@dataclass(frozen=True, slots=True)
class MessageTable:
    """One ICD message: its dataclass, frame id, DLC, whether it has CRC/COUNTER, signals."""

    name: str
    frame_id: int
    cls: type[Message]
    dlc: int
    e2e: bool
    crc_prefix: bytes
    signals: tuple[SignalTable, ...]


@dataclass(frozen=True, slots=True)
class AebDatabase:
    """The loaded cantools database (``dbc``), where it came from, and the per-message tables."""

    path: Path
    dbc: Any  # cantools.database.can.Database
    by_id: dict[int, MessageTable]
    by_class: dict[type[Message], MessageTable]

    def table(self, cls: type[Message]) -> MessageTable:
        return self.by_class[cls]


def default_dbc_path() -> Path:
    """The project's DBC: ``<repo>/dbc/aeb.dbc`` in a checkout; for an installed wheel
    ``<prefix>/share/aebd/dbc/aeb.dbc`` of the environment the package is installed in
    (``<prefix>/lib/pythonX.Y/site-packages/aebd``), which is ``sys.prefix`` unless another
    interpreter runs that environment's packages (a service's python with them on its path),
    else ``<sys.prefix>/share/aebd/dbc/aeb.dbc``."""
    package = Path(aebd.__file__).resolve().parent
    candidates = [package.parent / "dbc" / "aeb.dbc"]
    if len(package.parents) > 3:
        candidates.append(package.parents[3] / "share" / "aebd" / "dbc" / "aeb.dbc")
    candidates.append(Path(sys.prefix) / "share" / "aebd" / "dbc" / "aeb.dbc")
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    tried = ", ".join(str(c) for c in candidates)
    raise CodecError(f"cannot find the project's DBC (tried {tried})")


#: Loaded databases by (path, content), as :func:`aebd.codec.dbc_load.load_dbc` keeps the
#: car profiles' DBCs: every simulator, control cycle and campaign run in one process shares
#: one parse (4.9 ms); an edited file is loaded again. The databases are only read.
_LOADED: dict[tuple[str, bytes], AebDatabase] = {}


def load_database(dbc_path: str | Path | None = None) -> AebDatabase:
    """Load and check a DBC (None: the project's); any problem is one :class:`CodecError`.
    The same file with the same content gives the same :class:`AebDatabase` (loaded once)."""
    path = default_dbc_path() if dbc_path is None else Path(dbc_path)
    if not path.is_file():
        raise CodecError(f"{path}: DBC not found")
    return parsed_once(_LOADED, path, _load_database, CodecError)


def _load_database(path: Path, raw: bytes) -> AebDatabase:
    del raw  # cantools reads the file itself (its own decoding of a DBC)
    try:
        dbc = cantools.database.load_file(str(path), database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises many types; all mean "unusable DBC"
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise CodecError(f"{path}: cannot load DBC: {reason}") from exc
    problems: list[str] = []
    tables = [t for cls in ALL_MESSAGES if (t := _message_table(dbc, cls, problems)) is not None]
    if problems:
        raise CodecError(f"{path}: DBC does not match the ICD: " + "; ".join(problems))
    return AebDatabase(
        path=path,
        dbc=dbc,
        by_id={t.frame_id: t for t in tables},
        by_class={t.cls: t for t in tables},
    )


def _message_table(dbc: Any, cls: type[Message], problems: list[str]) -> MessageTable | None:
    name = message_name(cls)
    try:
        msg = dbc.get_message_by_name(name)
    except KeyError:
        problems.append(f"message {name} missing")
        return None
    n_before = len(problems)
    want_id = icd.FRAME_IDS[name]
    if msg.frame_id != want_id or msg.is_extended_frame:
        problems.append(f"{name} has id {msg.frame_id:#x}, the ICD says standard id {want_id:#x}")
    if msg.length != 8:
        problems.append(f"{name} has DLC {msg.length}, the ICD says 8")
    if msg.is_multiplexed():
        problems.append(f"{name} is multiplexed")
    signals = {s.name: s for s in msg.signals}
    e2e = name not in icd.NO_E2E
    if e2e:
        _check_e2e_signal(name, signals.get("CRC"), "CRC", 0, 8, problems)
        _check_e2e_signal(name, signals.get("COUNTER"), "COUNTER", 8, 4, problems)
    else:
        problems.extend(f"{name} must not have {n}" for n in ("CRC", "COUNTER") if n in signals)
    sig_tables = []
    names = signal_names(cls)
    for f in fields(cls):  # dataclass field order: the decoder builds cls(*values)
        field_name, signal_name = f.name, names[f.name]
        sig = signals.get(signal_name)
        if sig is None:
            problems.append(f"signal {name}.{signal_name} missing")
            continue
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        table = _signal_table(name, field_name, kind, sig, problems)
        if table is not None:
            sig_tables.append(table)
    if len(problems) != n_before:
        return None
    return MessageTable(
        name=name,
        frame_id=msg.frame_id,
        cls=cls,
        dlc=msg.length,
        e2e=e2e,
        crc_prefix=id_prefix(msg.frame_id),
        signals=tuple(sig_tables),
    )


def _check_e2e_signal(
    msg: str, sig: Any, name: str, start: int, length: int, problems: list[str]
) -> None:
    if sig is None:
        problems.append(f"signal {msg}.{name} missing")
        return
    if (
        sig.start != start
        or sig.length != length
        or sig.byte_order != "little_endian"
        or sig.is_signed
        or sig.scale != 1
        or sig.offset != 0
    ):
        problems.append(
            f"{msg}.{name} must be unsigned Intel bits {start}..{start + length - 1}, scale 1"
        )


def _signal_table(
    msg: str, field_name: str, kind: str, sig: Any, problems: list[str]
) -> SignalTable | None:
    where = f"{msg}.{sig.name}"
    if kind not in ("bool", "int", "float"):
        problems.append(f"{where}: field {field_name} has unsupported type {kind}")
        return None
    if sig.byte_order != "little_endian":
        problems.append(f"{where} is big-endian, the ICD says Intel (little-endian)")
        return None
    if sig.is_float or sig.is_multiplexer or sig.multiplexer_ids:
        problems.append(f"{where} must be a plain integer signal")
        return None
    scale, offset = float(sig.scale), float(sig.offset)
    if not (math.isfinite(scale) and scale > 0.0 and math.isfinite(offset)):
        problems.append(f"{where} needs a finite scale > 0 and a finite offset")
        return None
    if sig.start + sig.length > 64:
        problems.append(f"{where} does not fit in 8 bytes")
        return None
    cap_min = -(1 << (sig.length - 1)) if sig.is_signed else 0
    cap_max = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    phys_min = cap_min * scale + offset if sig.minimum is None else float(sig.minimum)
    phys_max = cap_max * scale + offset if sig.maximum is None else float(sig.maximum)
    raw_min = max(cap_min, math.ceil((phys_min - offset) / scale - _EPS))
    raw_max = min(cap_max, math.floor((phys_max - offset) / scale + _EPS))
    icd_min, icd_max, icd_res = icd.SIGNAL_RANGES[sig.name]
    tol = 1e-9 * max(1.0, abs(icd_min), abs(icd_max))
    if raw_min * scale + offset > icd_min + tol or raw_max * scale + offset < icd_max - tol:
        problems.append(f"{where} range does not cover the ICD's {icd_min}..{icd_max}")
    if scale > icd_res * (1 + 1e-9):
        problems.append(f"{where} resolution {scale} is coarser than the ICD's {icd_res}")
    return SignalTable(
        field=field_name,
        signal=sig.name,
        kind=kind,  # type: ignore[arg-type]  # checked above
        shift=sig.start,
        length=sig.length,
        mask=(1 << sig.length) - 1,
        signed=bool(sig.is_signed),
        scale=scale,
        offset=offset,
        raw_min=raw_min,
        raw_max=raw_max,
        cap_min=cap_min,
        cap_max=cap_max,
        wraps=sig.name in icd.WRAPPING_SIGNALS,
    )
