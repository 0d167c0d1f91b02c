"""A CAN frame as plain data (like opendbc's ``CanData``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class CanFrame:
    """A classic CAN frame: 11-bit ``arbitration_id`` and its payload ``data`` (8 bytes here)."""

    arbitration_id: int
    data: bytes
