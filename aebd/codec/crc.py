"""End-to-end CRC of the ICD: CRC-8/SAE-J1850 over the id (low byte, high byte) and bytes 1..7.

CRC-8/SAE-J1850: polynomial 0x1D, init 0xFF, final xor 0xFF, no reflection (check value 0x4B
for ``b"123456789"``). Computed by the maintained ``anycrc`` library.
"""

from __future__ import annotations

import anycrc

_MODEL = anycrc.Model("CRC8-SAE-J1850")

#: ``crc8_sae_j1850(data) -> int``: the bare CRC over ``data``.
crc8_sae_j1850 = _MODEL.calc


def id_prefix(arbitration_id: int) -> bytes:
    """The two bytes of the frame id that start the CRC input: low byte, then high byte."""
    return bytes((arbitration_id & 0xFF, (arbitration_id >> 8) & 0xFF))


def e2e_crc(arbitration_id: int, data: bytes | bytearray | memoryview) -> int:
    """The CRC byte the ICD requires for a frame with this id and payload (byte 0 ignored)."""
    return int(_MODEL.calc(id_prefix(arbitration_id) + bytes(data[1:8])))
