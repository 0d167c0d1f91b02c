"""End-to-end CRC of the ICD: CRC-8/SAE-J1850 over the id (low byte, high byte) and bytes 1..7.

CRC-8/SAE-J1850: polynomial 0x1D, init 0xFF, final xor 0xFF, no reflection (check value 0x4B
for ``b"123456789"``).

Two implementations of the one function, picked at import: interpreted, the maintained
``anycrc`` library (C, one call per frame); compiled by mypyc (docs/performance.md), the
256-entry table below, whose loop mypyc turns into native code that is several times
faster than the call into ``anycrc``. Tests check both against independent references.
"""

from __future__ import annotations

from typing import Final

import anycrc

_MODEL: Final = anycrc.Model("CRC8-SAE-J1850")
_POLY: Final = 0x1D


def _table() -> bytes:
    out = bytearray(256)
    for n in range(256):
        crc = n
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        out[n] = crc
    return bytes(out)


_TABLE: Final = _table()

#: True when this module runs as mypyc-compiled native code.
COMPILED: Final = not __file__.endswith((".py", ".pyc"))


def _table_update(crc: int, data: bytes, start: int) -> int:
    """The CRC register after feeding ``data[start:]`` to it, by table lookup."""
    for i in range(start, len(data)):
        crc = _TABLE[crc ^ data[i]]
    return crc


def crc8_table(data: bytes) -> int:
    """CRC-8/SAE-J1850 of ``data`` by table lookup (the compiled path)."""
    return _table_update(0xFF, data, 0) ^ 0xFF


def crc8_of_parts(head: bytes, data: bytes, start: int) -> int:
    """CRC-8/SAE-J1850 of ``head + data[start:]``: compiled, the table over both parts
    without building that; interpreted, ``anycrc`` over the concatenation."""
    if not COMPILED:
        return int(_MODEL.calc(head + data[start:]))
    return _table_update(_table_update(0xFF, head, 0), data, start) ^ 0xFF


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850 of ``data``: the table when compiled, else ``anycrc``."""
    return crc8_of_parts(b"", data, 0)


def id_prefix(arbitration_id: int) -> bytes:
    """The two bytes of the frame id that start the CRC input: low byte, then high byte."""
    return bytes((arbitration_id & 0xFF, (arbitration_id >> 8) & 0xFF))


def e2e_crc(arbitration_id: int, data: bytes | bytearray | memoryview) -> int:
    """The CRC byte the ICD requires for a frame with this id and payload (byte 0 ignored)."""
    return crc8_of_parts(id_prefix(arbitration_id), bytes(data[:8]), 1)
