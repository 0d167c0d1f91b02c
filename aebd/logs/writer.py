"""Log writers: python-can's, picked by file suffix, behind one small interface.

``.log`` is candump -L text (``(1700000000.123456) can0 120#0011223344556677``; python-can
appends `` R``/`` T`` for the direction), ``.asc`` Vector ASCII, ``.blf`` Vector binary;
``.log.gz``/``.asc.gz`` are gzip-compressed; ``.mf4`` is ASAM MDF4 (python-can's MF4 writer,
which needs asammdf: the `view` extra). Formats are python-can's own writers: nothing here
formats a line by hand.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Protocol

import can

from aebd.logs.errors import LogError

#: Suffixes :func:`open_writer` accepts (the last suffix, or the one before ``.gz``).
WRITE_SUFFIXES: tuple[str, ...] = (".log", ".asc", ".blf", ".mf4")


#: The one line saying MF4 needs asammdf, or None when it is installed.
def mf4_missing(path: Path) -> str | None:
    if importlib.util.find_spec("asammdf") is not None:
        return None
    return (
        f"{path}: MDF4 (.mf4) needs asammdf (the 'view' extra: pip install 'aebd[view]'), "
        "which is not installed"
    )


class MessageSink(Protocol):
    """What a recorder writes to: a python-can ``MessageWriter`` or a test double."""

    def on_message_received(self, msg: can.Message) -> None: ...

    def stop(self) -> None: ...


def log_format(path: Path) -> str:
    """The format suffix of ``path`` (``.log``, ``.asc``, ``.blf``), ``.gz`` looked through."""
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes = suffixes[:-1]
    return suffixes[-1] if suffixes else ""


def open_writer(path: Path, channel: str = "can0") -> MessageSink:
    """Open python-can's writer for ``path``'s suffix; :class:`LogError` with one line if not."""
    fmt = log_format(path)
    if fmt not in WRITE_SUFFIXES:
        raise LogError(
            f"{path}: cannot record to a {fmt or 'suffix-less'} file "
            f"(use one of {', '.join(WRITE_SUFFIXES)}, optionally + .gz)"
        )
    if fmt in (".blf", ".mf4") and path.suffix.lower() == ".gz":
        raise LogError(f"{path}: python-can cannot gzip a {fmt} file")
    if fmt == ".mf4":
        missing = mf4_missing(path)
        if missing:
            raise LogError(missing)
    try:
        if fmt == ".log":
            writer: MessageSink = can.Logger(path, channel=channel)
        else:
            writer = can.Logger(path)
    except OSError as exc:
        raise LogError(f"{path}: cannot open for writing: {exc.strerror or exc}") from None
    return writer


def make_message(
    arbitration_id: int, data: bytes, t_s: float, is_rx: bool, channel: str
) -> can.Message:
    """The python-can message for one classic 11-bit frame."""
    return can.Message(
        timestamp=t_s,
        arbitration_id=arbitration_id,
        is_extended_id=arbitration_id > 0x7FF,
        data=data,
        is_rx=is_rx,
        channel=channel,
        check=False,
    )


class SyncWriter:
    """A blocking writer for offline use (replay output): every frame is written, in order."""

    def __init__(self, sink: MessageSink, channel: str = "can0") -> None:
        self._sink = sink
        self._channel = channel

    def rx(self, arbitration_id: int, data: bytes, t_s: float) -> None:
        self._sink.on_message_received(make_message(arbitration_id, data, t_s, True, self._channel))

    def tx(self, arbitration_id: int, data: bytes, t_s: float) -> None:
        self._sink.on_message_received(
            make_message(arbitration_id, data, t_s, False, self._channel)
        )

    def close(self) -> None:
        self._sink.stop()
